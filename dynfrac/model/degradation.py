"""Degradation functions of the phase field φ (1 intact, 0 broken).

Pointwise, scalar, Numba-compiled functions; they also accept NumPy arrays
when called through their ``.py_func`` (they are polynomials).

A *degradation set* returns ``(g, g', w, w')`` at φ:
  g -- elastic degradation (P = g ∂e/∂F), g(1) = 1, g(0) = 0
  w -- failure-threshold function (energy w(φ) e_c), w(1) = 0, w(0) = 1
A *kinetic degradation* returns ``(f, f')`` from ``(g, g', g_delta)``: the
mass density is ρ f(φ). A *mass treatment* (``MASSES``) says where the scheme
evaluates it: at the node's own φ (the paper's) or from the g_e of the node's
four elements.

Adding a set: write one function below and add it to ``DEGRADATIONS``
(or ``KINETICS``); nothing else in the code needs to change.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numba


@numba.njit(cache=True, inline="always")
def kkl(phi):
    """Karma–Kessler–Levine: g = 4φ³ − 3φ⁴, w = 1 − g."""
    p2 = phi * phi
    g = 4.0 * p2 * phi - 3.0 * p2 * p2
    dg = 12.0 * p2 - 12.0 * p2 * phi
    return g, dg, 1.0 - g, -dg


@numba.njit(cache=True, inline="always")
def modified(phi):
    """Modified model of the paper (less lattice pinning): g = φ⁴, w = 1 − φ."""
    p2 = phi * phi
    return p2 * p2, 4.0 * p2 * phi, 1.0 - phi, -1.0 + 0.0 * phi


@numba.njit(cache=True, inline="always")
def kinetic_g(g, dg, g_delta):
    """f = g: the process-zone wave speed equals c_s (mass vanishes when broken)."""
    return g, dg


@numba.njit(cache=True, inline="always")
def kinetic_one(g, dg, g_delta):
    """f = 1: undegraded mass (the early KKL choice)."""
    return 1.0 + 0.0 * g, 0.0 * dg


@numba.njit(cache=True, inline="always")
def kinetic_g_delta(g, dg, g_delta):
    """f = (g + g_δ)/(1 + g_δ): mass floor g_δ/(1+g_δ) in broken material."""
    s = 1.0 / (1.0 + g_delta)
    return (g + g_delta) * s, dg * s


@dataclass(frozen=True)
class DegradationSet:
    """A named pair (g, w) with derivatives: ``fn(phi) -> (g, g', w, w')``."""

    name: str
    fn: Callable
    description: str


@dataclass(frozen=True)
class Kinetic:
    """A named kinetic degradation ``fn(g, g', g_delta) -> (f, f')``.

    ``floor(g_delta)`` is min over φ∈[0,1] of f, used for the light-mass
    stability limit.
    """

    name: str
    fn: Callable
    floor: Callable[[float], float]
    description: str


DEGRADATIONS: dict[str, DegradationSet] = {
    "kkl": DegradationSet("kkl", kkl, "g = 4φ³ − 3φ⁴, w = 1 − g"),
    "modified": DegradationSet("modified", modified, "g = φ⁴, w = 1 − φ"),
}

KINETICS: dict[str, Kinetic] = {
    "g": Kinetic("g", kinetic_g, lambda gd: 0.0, "f = g"),
    "one": Kinetic("one", kinetic_one, lambda gd: 1.0, "f = 1"),
    "g_delta": Kinetic(
        "g_delta", kinetic_g_delta, lambda gd: gd / (1.0 + gd), "f = (g + g_δ)/(1 + g_δ)"
    ),
}


@dataclass(frozen=True)
class MassTreatment:
    """Where the scheme evaluates a node's mass factor f_n (``model.mass``).

    ``g_delta_min``: the smallest g_δ (kinetic 'g_delta') that runs with it — below, nearly massless broken
    nodes diverge at any Δt (validation/vanishing_mass.md for 'nodal', validation/element_mass.md for
    'element').
    """

    name: str
    description: str
    g_delta_min: float


MASSES: dict[str, MassTreatment] = {
    "nodal": MassTreatment("nodal", "f_n = f(g(φ_n)), the node's own φ (the paper's scheme)", 1e-3),
    "element": MassTreatment(
        "element", "f_n = f(ḡ_n), ḡ_n = the mean of the g_e of the node's four elements (the weights its "
                   "stiffness is built from: 4, 2, 1 over 16 on its 3 × 3 nodes)", 1e-4),
}
