"""Strain energy densities e(F) (units of μ) and their first Piola–Kirchhoff
stress P⁰ = ∂e/∂F, pointwise.

Each energy is a pair of Numba-compiled scalar functions with the signature
``energy(Fxx, Fxy, Fyx, Fyy, j_min) -> e`` and
``stress(Fxx, Fxy, Fyx, Fyy, j_min) -> (Pxx, Pxy, Pyx, Pyy)``, where
F_ij = δ_ij + ∂_j u_i (so Fxy = ∂u_x/∂y). ``j_min`` is the regularisation
cut-off of the neo-Hookean energy; energies that do not need it ignore it.

Adding an energy: write the two functions and add one ``StrainEnergy`` to
``ENERGIES``. ``linearisation`` names the energy's small-strain limit (used
for the nonlinear length ℓ); ``c_d`` is its dilatational wave speed in c_s.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numba


@numba.njit(cache=True, inline="always")
def inv_j2(J, j_min):
    """Regularised 1/J² and its derivative, C¹ for every J.

    J ≥ J_min: 1/J² (the paper's unregularised branch);
    0 ≤ J < J_min: 8/(J + J_min)² − 1/J_min² (paper §A.3);
    J < 0: linear continuation of that branch from J = 0, so that inverted
    (fully broken) elements keep a finite energy instead of the divergence at
    J = −J_min.
    """
    # one division serves both branches (1/J above J_min, 1/(J + J_min) below): where a vectorised loop
    # evaluates every branch and selects, this halves the divisions (the same values either way)
    r = 1.0 / (J if J >= j_min else (J + j_min if J >= 0.0 else 1.0))
    r2 = r * r
    if J >= j_min:
        return r2, -2.0 * r2 * r
    if J >= 0.0:
        return 8.0 * r2 - 1.0 / (j_min * j_min), -16.0 * r2 * r
    jm2 = 1.0 / (j_min * j_min)
    slope = -16.0 * jm2 / j_min
    return 7.0 * jm2 + slope * J, slope


@numba.njit(cache=True, inline="always")
def neo_hookean_energy(Fxx, Fxy, Fyx, Fyy, j_min):
    """2D incompressible neo-Hookean: e = ½(F:F + 1/J² − 3), regularised."""
    J = Fxx * Fyy - Fxy * Fyx
    h, _ = inv_j2(J, j_min)
    return 0.5 * (Fxx * Fxx + Fxy * Fxy + Fyx * Fyx + Fyy * Fyy + h - 3.0)


@numba.njit(cache=True, inline="always")
def neo_hookean_stress(Fxx, Fxy, Fyx, Fyy, j_min):
    """P = F + ½ h'(J) cof F  (= F − J⁻³ cof F for J ≥ J_min)."""
    J = Fxx * Fyy - Fxy * Fyx
    _, dh = inv_j2(J, j_min)
    c = 0.5 * dh
    # cof F = [[Fyy, -Fyx], [-Fxy, Fxx]]
    return Fxx + c * Fyy, Fxy - c * Fyx, Fyx - c * Fxy, Fyy + c * Fxx


@numba.njit(cache=True, inline="always")
def linear_energy(Fxx, Fxy, Fyx, Fyy, j_min):
    """Linear elastic approximation: e = (tr ε)² + tr(ε²), ε = sym(F − I)."""
    exx = Fxx - 1.0
    eyy = Fyy - 1.0
    exy = 0.5 * (Fxy + Fyx)
    tr = exx + eyy
    return tr * tr + exx * exx + eyy * eyy + 2.0 * exy * exy


@numba.njit(cache=True, inline="always")
def linear_stress(Fxx, Fxy, Fyx, Fyy, j_min):
    """∂e/∂F of the linear energy: P = 2 tr(ε) I + 2 ε."""
    exx = Fxx - 1.0
    eyy = Fyy - 1.0
    tr2 = 2.0 * (exx + eyy)
    s = Fxy + Fyx
    return tr2 + 2.0 * exx, s, s, tr2 + 2.0 * eyy


@dataclass(frozen=True)
class StrainEnergy:
    """A named strain energy density with its stress.

    Attributes:
      name: configuration name.
      energy, stress: Numba scalar functions (see module docstring).
      c_d: dilatational wave speed of the small-strain limit, in c_s.
      linearisation: name of the energy's linear-elastic approximation.
    """

    name: str
    energy: Callable
    stress: Callable
    c_d: float
    linearisation: str
    description: str


ENERGIES: dict[str, StrainEnergy] = {
    "neo-hookean": StrainEnergy(
        "neo-hookean",
        neo_hookean_energy,
        neo_hookean_stress,
        2.0,
        "linear",
        "2D incompressible neo-Hookean, ½(F:F + 1/J² − 3), J_min-regularised",
    ),
    "linear": StrainEnergy(
        "linear",
        linear_energy,
        linear_stress,
        2.0,
        "linear",
        "linear elastic approximation (tr ε)² + tr(ε²) (ℓ = 0)",
    ),
}


def strain_energy(energy: str | StrainEnergy) -> StrainEnergy:
    """The entry of ``ENERGIES`` named ``energy``, or ``energy`` itself if it is one already (a resolved
    ``ModelParameters.physics.energy``)."""
    return energy if isinstance(energy, StrainEnergy) else ENERGIES[energy]
