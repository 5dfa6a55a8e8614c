"""Apply the model's scalar constitutive functions to whole arrays.

The constitutive law is written once, as scalar functions in
``dynfrac.model``; these generic compiled maps evaluate it element by element
over arrays for the vectorised backends and the diagnostics. No physics here.
"""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=False)  # takes a dispatcher argument: numba cannot cache those across processes
def _map_energy(fn, Fxx, Fxy, Fyx, Fyy, j_min, out):
    a, b, c, d, o = Fxx.ravel(), Fxy.ravel(), Fyx.ravel(), Fyy.ravel(), out.ravel()
    for k in range(o.size):
        o[k] = fn(a[k], b[k], c[k], d[k], j_min)


@numba.njit(cache=False)
def _map_stress(fn, Fxx, Fxy, Fyx, Fyy, j_min, Pxx, Pxy, Pyx, Pyy):
    a, b, c, d = Fxx.ravel(), Fxy.ravel(), Fyx.ravel(), Fyy.ravel()
    p, q, r, s = Pxx.ravel(), Pxy.ravel(), Pyx.ravel(), Pyy.ravel()
    for k in range(p.size):
        p[k], q[k], r[k], s[k] = fn(a[k], b[k], c[k], d[k], j_min)


def energy_on(energy, F, j_min: float) -> np.ndarray:
    """e(F) for a tuple F = (Fxx, Fxy, Fyx, Fyy) of equal-shape arrays."""
    F = [np.ascontiguousarray(x, dtype=np.float64) for x in F]
    out = np.empty_like(F[0])
    _map_energy(energy.energy, *F, float(j_min), out)
    return out


def stress_on(energy, F, j_min: float) -> tuple[np.ndarray, ...]:
    """∂e/∂F for a tuple F = (Fxx, Fxy, Fyx, Fyy) of equal-shape arrays."""
    F = [np.ascontiguousarray(x, dtype=np.float64) for x in F]
    P = tuple(np.empty_like(F[0]) for _ in range(4))
    _map_stress(energy.stress, *F, float(j_min), *P)
    return P
