"""The run's per-row observation in one parallel pass (``dynfrac.kernels.observe``), as a kernel template.

The discrete energies of ``operators.discrete_energies`` and the damping power of
``diagnostics.budget.damping_power``, summed row by row (``prange``) into per-row partials that are then added
in row order, so the result does not depend on the thread count. The model functions are bound per run by
``dynfrac.kernels.cache`` (``energy_fn``, ``degr_fn``, ``kin_fn``) as they are (``BIND_AS_IS``).
"""
from __future__ import annotations

import numba
import numpy as np

#: the cache binds the model functions themselves, not NumPy-error-model recompilations
BIND_AS_IS = True

#: bound in the generated module (``dynfrac.kernels.cache.kernel_module``)
energy_fn = stress_fn = degr_fn = kin_fn = None

#: columns of the per-row partials
T_, US_, UG_, UW_, PD_, V2_ = range(6)


@numba.njit(nogil=True, inline="always")
def _gbar(phi, j, i):  # pragma: no cover - compiled
    """ḡ of interior node (j, i): the node mean of its elements' g_e (``operators.mass_factor``, its order)."""
    acc = 0.0
    for m in range(j - 1, j + 1):
        for n in range(i - 1, i + 1):
            acc += 0.25 * (degr_fn(np.float64(phi[m, n]))[0] + degr_fn(np.float64(phi[m, n + 1]))[0]
                           + degr_fn(np.float64(phi[m + 1, n]))[0] + degr_fn(np.float64(phi[m + 1, n + 1]))[0])
    return 0.25 * acc


@numba.njit(parallel=True, nogil=True)
def observe(phi, ux, uy, vx, vy, eta, h, j_min, g_delta, element, out):  # pragma: no cover - compiled
    """out[:] = (Σ f|v|², Σ_e g_e e(F_e), Σ_edges (Δφ)², Σ w, Σ_interior f η (∇²v)·v, max |v|²) over the node
    arrays (any float dtype, evaluated in float64); ``eta``: (nx,) damping per column; ``element``: f of the
    interior nodes is the element mass's, f(ḡ_n) (``operators.mass_factor``). Sums are per unit area of the
    grid (the caller multiplies by Δ² and the constants)."""
    ny, nx = phi.shape
    inv = 0.5 / h
    ih2 = 1.0 / (h * h)
    part = np.zeros((ny, 6))
    for j in numba.prange(ny):
        T = Us = Ug = Uw = Pd = v2max = 0.0
        for i in range(nx):
            p = np.float64(phi[j, i])
            g, dg, w, _ = degr_fn(p)
            f, _ = kin_fn(g, dg, g_delta)
            if element and 0 < j < ny - 1 and 0 < i < nx - 1:
                f = kin_fn(_gbar(phi, j, i), 0.0, g_delta)[0]
            ax, ay = np.float64(vx[j, i]), np.float64(vy[j, i])
            v2 = ax * ax + ay * ay
            T += f * v2
            Uw += w
            v2max = max(v2max, v2)
            if i < nx - 1:
                d = np.float64(phi[j, i + 1]) - p
                Ug += d * d
            if j < ny - 1:
                d = np.float64(phi[j + 1, i]) - p
                Ug += d * d
                if i < nx - 1:
                    a, b = np.float64(ux[j, i]), np.float64(ux[j, i + 1])
                    c, e = np.float64(ux[j + 1, i]), np.float64(ux[j + 1, i + 1])
                    q, r = np.float64(uy[j, i]), np.float64(uy[j, i + 1])
                    s, t = np.float64(uy[j + 1, i]), np.float64(uy[j + 1, i + 1])
                    Fxx = 1.0 + ((b - a) + (e - c)) * inv
                    Fxy = ((c - a) + (e - b)) * inv
                    Fyx = ((r - q) + (t - s)) * inv
                    Fyy = 1.0 + ((s - q) + (t - r)) * inv
                    ge = 0.25 * (g + degr_fn(np.float64(phi[j, i + 1]))[0] + degr_fn(np.float64(phi[j + 1, i]))[0]
                                 + degr_fn(np.float64(phi[j + 1, i + 1]))[0])
                    Us += ge * energy_fn(Fxx, Fxy, Fyx, Fyy, j_min)
            if 0 < j < ny - 1 and 0 < i < nx - 1 and eta[i] != 0.0:
                lx = (np.float64(vx[j, i + 1]) + np.float64(vx[j, i - 1]) + np.float64(vx[j + 1, i])
                      + np.float64(vx[j - 1, i]) - 4.0 * ax) * ih2
                ly = (np.float64(vy[j, i + 1]) + np.float64(vy[j, i - 1]) + np.float64(vy[j + 1, i])
                      + np.float64(vy[j - 1, i]) - 4.0 * ay) * ih2
                Pd += f * eta[i] * (lx * ax + ly * ay)
        part[j, T_], part[j, US_], part[j, UG_], part[j, UW_], part[j, PD_], part[j, V2_] = T, Us, Ug, Uw, Pd, v2max
    for k in range(5):
        acc = 0.0
        for j in range(ny):
            acc += part[j, k]
        out[k] = acc
    m = 0.0
    for j in range(ny):
        m = max(m, part[j, V2_])
    out[V2_] = m
