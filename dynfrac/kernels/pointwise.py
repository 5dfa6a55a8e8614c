"""Apply the model's scalar constitutive functions to whole arrays.

The constitutive law is written once, as scalar functions in
``dynfrac.model``; these generic compiled maps evaluate it element by element
over arrays for the vectorised backends and the diagnostics. No physics here.
"""
from __future__ import annotations

import numpy as np


def pointwise_module(energy_name: str):
    """The cached pointwise kernels (``pointwise_kernels.py``) bound to the strain energy ``energy_name``."""
    from .cache import kernel_module

    return kernel_module("pointwise_kernels", energy=energy_name, degradation="kkl", kinetic="g_delta")


def energy_on(energy, F, j_min: float) -> np.ndarray:
    """e(F) for a tuple F = (Fxx, Fxy, Fyx, Fyy) of equal-shape arrays."""
    F = [np.ascontiguousarray(x, dtype=np.float64) for x in F]
    out = np.empty_like(F[0])
    pointwise_module(energy.name).map_energy(*F, float(j_min), out)
    return out


def stress_on(energy, F, j_min: float) -> tuple[np.ndarray, ...]:
    """∂e/∂F for a tuple F = (Fxx, Fxy, Fyx, Fyy) of equal-shape arrays."""
    F = [np.ascontiguousarray(x, dtype=np.float64) for x in F]
    P = tuple(np.empty_like(F[0]) for _ in range(4))
    pointwise_module(energy.name).map_stress(*F, float(j_min), *P)
    return P
