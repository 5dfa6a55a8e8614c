"""The scheme's point operators, written once (§A.1–A.2): used by every backend.

Scalar ``@numba.njit`` functions that the ``cpu`` kernels inline, the ``cuda`` kernels call as device
functions, and ``reference`` applies to whole arrays through ``py_func`` (so they are written with
operators and ``np.minimum``/``np.maximum`` that mean the same on a float and on an ndarray). Changing one
changes every backend; the kernel cache (``dynfrac.kernels.cache``) hashes this file.

Units: Δ (``h``) in ξ, Δt in ξ/c_s, energies in μ, F dimensionless.
"""
from __future__ import annotations

import numba
import numpy as np

_POINT = dict(inline="always", error_model="numpy")


@numba.njit(**_POINT)
def corner_F(a, b, c, d, p, q, r, s, inv):
    """F = I + ∇u at an element centre from its corners, Eq. (A.5): u_x at the corners a b (lower row,
    left → right) and c d (upper row), u_y at p q / r s; ``inv`` = 1/(2Δ). Returns (Fxx, Fxy, Fyx, Fyy)."""
    Fxx = 1.0 + ((b - a) + (d - c)) * inv
    Fxy = ((c - a) + (d - b)) * inv
    Fyx = ((q - p) + (s - r)) * inv
    Fyy = 1.0 + ((r - p) + (s - q)) * inv
    return Fxx, Fxy, Fyx, Fyy


@numba.njit(**_POINT)
def phi_rate(kappa, lap, dg, e_node, dw, e_c, df, v2):
    """G = κ∇²φ − g′e − w′e_c + ½f′|v|² (so that ∂tφ = χG before the clamps), Eq. (A.3)."""
    return kappa * lap - dg * e_node - dw * e_c + 0.5 * df * v2


@numba.njit(**_POINT)
def phi_euler(p, chidt, G):
    """One forward-Euler step of φ with irreversibility (∂tφ ≤ 0) and φ ≥ 0 (an explicit step can overshoot
    below 0 where e is large, and g(φ < 0) < 0 is a negative stiffness)."""
    return np.maximum(np.minimum(p + chidt * G, p), 0.0)


@numba.njit(**_POINT)
def released_local(g0, g1, w0, w1, f0, f1_inv, f1, e_node, e_c, v2):
    """The local part of the energy a node's φ update released at frozen u and momentum f v
    (``reference.booked_dissipation``): −Δg e − Δw e_c + ½|v|² f0 (f1 − f0)/f1 (``f1_inv`` = 1/f1)."""
    return -(g1 - g0) * e_node - (w1 - w0) * e_c + 0.5 * v2 * f0 * (f1 - f0) * f1_inv


@numba.njit(**_POINT)
def beeman_u(u, v, a_new, a_old, dt, dt6):
    """u_{n+1} = u_n + v_n Δt + (4a_n − a_{n−1}) Δt²/6 (``dt6`` = Δt²/6), Eq. (A.12)."""
    return u + v * dt + (4.0 * a_new - a_old) * dt6


@numba.njit(**_POINT)
def beeman_v(v, a_tilde, a_new, a_old, dt12):
    """v_{n+1} = v_n + (5ã + 8a_n − a_{n−1}) Δt/12 (``dt12`` = Δt/12), Eq. (A.13), ã the second acceleration;
    where a backend splits the sum (the cpu sweep, the cuda passes) ``a_tilde`` is the part of ã known when
    this is evaluated and the rest is added as 5Δt/12 · (∇·P_{n+1})/f by the completion."""
    return v + (5.0 * a_tilde + 8.0 * a_new - a_old) * dt12


@numba.njit(**_POINT)
def column_rule(mirror, interior, held):
    """A left/right boundary column's value after an update: its interior neighbour's (``mirror``: ∂x = 0)
    or its value before the update (fixed)."""
    return interior if mirror else held
