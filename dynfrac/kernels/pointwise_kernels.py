"""Pointwise maps of the constitutive law over arrays (``dynfrac.kernels.pointwise``) and the fused
force of the static relaxation (``dynfrac.setups.relax``), as a kernel template.

The strain energy is called through the module globals ``energy_fn`` / ``stress_fn`` that
``dynfrac.kernels.cache`` binds per energy in a generated copy compiled with ``cache=True``
(``degr_fn``, ``kin_fn`` are bound too and unused). The model functions are bound as they are
(``BIND_AS_IS``: their own error model), so every value is the one the model function gives.
"""
from __future__ import annotations

import numba

#: the cache binds the model functions themselves, not NumPy-error-model recompilations
BIND_AS_IS = True

_OPTS = dict(nogil=True)

#: bound in the generated module (``dynfrac.kernels.cache.kernel_module``)
energy_fn = stress_fn = degr_fn = kin_fn = None


@numba.njit(**_OPTS)
def map_energy(Fxx, Fxy, Fyx, Fyy, j_min, out):
    a, b, c, d, o = Fxx.ravel(), Fxy.ravel(), Fyx.ravel(), Fyy.ravel(), out.ravel()
    for k in range(o.size):
        o[k] = energy_fn(a[k], b[k], c[k], d[k], j_min)


@numba.njit(**_OPTS)
def map_stress(Fxx, Fxy, Fyx, Fyy, j_min, Pxx, Pxy, Pyx, Pyy):
    a, b, c, d = Fxx.ravel(), Fxy.ravel(), Fyx.ravel(), Fyy.ravel()
    p, q, r, s = Pxx.ravel(), Pxy.ravel(), Pyx.ravel(), Pyy.ravel()
    for k in range(p.size):
        p[k], q[k], r[k], s[k] = stress_fn(a[k], b[k], c[k], d[k], j_min)


@numba.njit(**_OPTS)
def fused_force(ux, uy, g_e, h, j_min, P, fx, fy):  # pragma: no cover - compiled
    """∇·(g_e P(F(u))) at interior nodes in one pass, operation for operation as
    ``element_F`` → ``stress_on`` → ``g_e·P`` → ``divergence`` (so bit for bit the same)."""
    ny, nx = ux.shape
    inv = 0.5 / h
    for j in range(ny - 1):
        for i in range(nx - 1):
            dxx = (ux[j, i + 1] - ux[j, i]) + (ux[j + 1, i + 1] - ux[j + 1, i])
            dxy = (ux[j + 1, i] - ux[j, i]) + (ux[j + 1, i + 1] - ux[j, i + 1])
            dyx = (uy[j, i + 1] - uy[j, i]) + (uy[j + 1, i + 1] - uy[j + 1, i])
            dyy = (uy[j + 1, i] - uy[j, i]) + (uy[j + 1, i + 1] - uy[j, i + 1])
            a, b, c, d = stress_fn(1.0 + dxx * inv, dxy * inv, dyx * inv, 1.0 + dyy * inv, j_min)
            g = g_e[j, i]
            P[0, j, i] = g * a
            P[1, j, i] = g * b
            P[2, j, i] = g * c
            P[3, j, i] = g * d
    for j in range(ny - 2):
        for i in range(nx - 2):
            dx = P[0, j + 1, i + 1] - P[0, j + 1, i] + P[0, j, i + 1] - P[0, j, i]
            dy = P[1, j + 1, i + 1] - P[1, j, i + 1] + P[1, j + 1, i] - P[1, j, i]
            fx[j, i] = (dx + dy) * inv
            dx = P[2, j + 1, i + 1] - P[2, j + 1, i] + P[2, j, i + 1] - P[2, j, i]
            dy = P[3, j + 1, i + 1] - P[3, j, i + 1] + P[3, j + 1, i] - P[3, j, i]
            fy[j, i] = (dx + dy) * inv
