"""Explicit stability limits of the scheme, from the tangent stiffness of the strain energy.

Units: Δ in ξ, time in ξ/c_s, moduli in μ (ρ = 1). Pointwise: no arrays of the grid.

The discrete gradient of Eq. (A.5) has the Fourier symbol D = (2/Δ) e^{iθ} d with
d = (sin(a/2) cos(b/2), cos(a/2) sin(b/2)), (a, b) = (k_x Δ, k_y Δ); d fills the square
|d_x ± d_y| ≤ 1 whose vertices are ±e_x, ±e_y. For a uniform state of deformation gradient F
the lattice's squared frequency is the largest eigenvalue of the acoustic matrix
A(d)_ij = C_iαjβ(F) d_α d_β times 4/Δ², C = ∂²e/∂F∂F the tangent modulus. λ_max(A(d)) is a
maximum of quadratic forms convex in d (strong ellipticity), so its largest value on the square is
at a vertex: ω_max² = (4/Δ²) max(λ_max A(e_x), λ_max A(e_y)). With the Beeman constant
C_B = √3 (``beeman_stability_constant``), Δt ≤ C_B/ω_max: at F = I, linear or neo-Hookean, this is
C_B Δ/(2 c_d), c_d = 2. A stretched neo-Hookean far field (F = diag(1, 1+s)) is softer, but the same
stretch beside a free surface, laterally contracted to J = 1, is stiffer along x (C_xxxx = 1 + 3(1+s)²):
at the grips' strain both states are evaluated and the smallest limit kept (``elastic_states``). A
prestrained 𝒲/Γ0 = 50 strip (s = 1.16) that blew up at 0.87 × the unstrained limit is refused by it.

Light mass. A node of mass f Δ² (f = f_min at φ = 0) whose four elements have g_e ≤ ¾ (its own
g = 0, three intact corners) and whose neighbours are heavy (f ≈ 1, effectively fixed on its time
scale) oscillates at ω² = λ_max(K)/(f Δ²), K = ¾ (A(e_x) + A(e_y)) its own stiffness (each element
sees the node's displacement δ through δF = (δ/2Δ) u ⊗ (±1, ±1)); evaluated at the same states.
For the linear energy K = 3.75 I: Δt ≤ C_B Δ √(f_min/3.75), 1.79× the older lattice-mode estimate
C_B Δ/(2c_d) √(f_min/¾). Damaged elements compressed into the J < J_min branch of the neo-Hookean
energy are much stiffer (e_JJ = 24/(J + J_min)⁴, up to 1.5·10⁴ at J = 0); their stiffness is g_e C with
g_e → 0 in broken material, which no load-time bound can see: the run's finite-state guard stops such
a run (exit 3) with its last good checkpoint.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .energies import StrainEnergy, strain_energy

#: safety fraction applied to every limit when a given time step is checked
SAFETY = 0.9
#: fraction of the mechanical limit that ``time.dt = "auto"`` takes, per strain energy (others: the
#: smallest). Measured (validation/time_step.md, time_step_stability.json): linear — the ℓ = 0 H = 60ξ
#: tip-split ran at 0.9× and 0.8× and passed the accuracy criteria. Neo-Hookean — a 6ξ strip at 24 % grip
#: strain blew up at 0.9× once a branch reached the grip row (ran at 0.81×); the KKL H = 60ξ, 𝒲/Γ0 = 3
#: strip blew up in its branches after the tip-split at 0.8× and 0.59× (with 12–18 φ sub-steps too, so
#: not the φ update): the broken material of a branch is compressed into the stiff J < J_min branch, which
#: no load-time bound sees, and how far that outruns the light-mass bound depends on the mass floor.
#: Session 9, with the branches left to grow into the grips (d/H = 4, ≈ 80ξ past the fork): at g_δ = 10⁻²
#: 0.5× ran on the KKL H = 60ξ strips at 𝒲/Γ0 = 2.65, 2.8 and 3 → 0.44× (0.88 of that; 3 φ sub-steps);
#: at g_δ = 10⁻³ (𝒲/Γ0 = 2.8) 0.5× blew up at t = 147 in a branch, 0.44× and 0.4× ran → 0.4×.
#: Keys: (energy, whether the mass floor is at least that of g_δ = 10⁻²).
AUTO_FRACTIONS = {("linear", True): 0.8, ("linear", False): 0.8,
                  ("neo-hookean", True): 0.44, ("neo-hookean", False): 0.4}
#: the mass floor f_min = g_δ/(1 + g_δ) from which the larger neo-Hookean fraction holds
HEAVY_FLOOR = 1e-2 / (1.0 + 1e-2)
#: ``model.mass = "element"``: the fractions its runs were made, and pass, at (validation/element_mass.md)
AUTO_FRACTIONS_ELEMENT = {"linear": 0.8, "neo-hookean": 0.4}
#: (energy, degradation) pairs whose runs need less than the tables above give (the smaller applies). The
#: modified set with the neo-Hookean energy (ℓ > 0): its broken zone is wider than KKL's (w = 1 − φ breaks
#: at e > e_c/4), and at 0.44× the H = 60ξ strip at 𝒲/Γ0 = 2.2 ran away (|v| = 1.4·10⁴ c_s at t = 74, in
#: the broken rows below the tip); at 0.33× 𝒲/Γ0 = 2.2, 2.4 and 2.8 ran to d/H = 4 or 60ξ past their
#: tip-splits; at 2.2, 0.22× ran to 30ξ past its split and Δt = 8·10⁻⁴ past it (to t = 128, stopped by
#: hand) → 0.3× (0.9 of 0.33, 0.68 of 0.44; session 10,
#: validation/time_step.md item 6).
AUTO_FRACTIONS_PAIR = {("neo-hookean", "modified"): 0.3}


def auto_fraction(energy: str, mass: str = "nodal", mass_floor: float = HEAVY_FLOOR,
                  degradation: str = "kkl") -> float:
    """The fraction of the mechanical limit ``time.dt = "auto"`` takes for ``energy``, ``mass``, the mass
    floor f_min (``ModelParameters.mass_floor``) and ``degradation``; an energy not in the tables gets the
    smallest fraction."""
    if mass == "element":
        f = AUTO_FRACTIONS_ELEMENT.get(energy, min(AUTO_FRACTIONS_ELEMENT.values()))
    else:
        f = AUTO_FRACTIONS.get((energy, mass_floor >= HEAVY_FLOOR * (1.0 - 1e-12)), min(AUTO_FRACTIONS.values()))
    return min(f, AUTO_FRACTIONS_PAIR.get((energy, degradation), f))


#: largest φ sub-step ``time.phi_substeps = "auto"`` takes, ξ/c_s: forward Euler's error in φ, not its
#: stability, sets it (validation/time_step.md: at β = 2.8 the tip drifted 1.1ξ over 60ξ of travel with
#: φ steps of 0.016, 0.38ξ with 0.004; β = 0.28 and 2.8 both pass at 0.0023)
PHI_STEP_MAX = 2.5e-3


def tangent_modulus(energy: str | StrainEnergy, F: tuple[float, float, float, float], j_min: float = 0.2,
                    h: float = 1e-6) -> np.ndarray:
    """C[a, b] = ∂P_a/∂F_b (μ) at F, components ordered (xx, xy, yx, yy); central differences of the
    energy's own stress function (relative error ~1e-9). ``energy``: a name in ``ENERGIES`` or its entry
    (here and in the limits below)."""
    stress = strain_energy(energy).stress.py_func
    C = np.zeros((4, 4))
    for b in range(4):
        Fp, Fm = list(F), list(F)
        Fp[b] += h
        Fm[b] -= h
        C[:, b] = (np.array(stress(*Fp, j_min)) - np.array(stress(*Fm, j_min))) / (2.0 * h)
    return 0.5 * (C + C.T)


def acoustic_matrices(C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A(e_x), A(e_y): A(n)_ij = C_iαjβ n_α n_β (2 × 2, μ)."""
    ax = C[np.ix_([0, 2], [0, 2])]  # (xx, yx): derivatives along x
    ay = C[np.ix_([1, 3], [1, 3])]  # (xy, yy): derivatives along y
    return ax, ay


def _lam_max(a: np.ndarray) -> float:
    return float(np.max(np.linalg.eigvalsh(a)))


@dataclass(frozen=True)
class StabilityLimits:
    """Largest stable Δt (ξ/c_s) of each explicit mechanism, for one Δ (before the safety fraction).

    ``diffusion`` is the limit of one forward-Euler φ step; with ``phi_substeps`` = k sub-steps per
    step the step may be k times longer (``diffusion_substepped``).
    """

    elastic: float  #: fastest lattice mode of intact material at F = I and at the far-field strain
    diffusion: float  #: forward Euler for φ: Δ² / (4 χ κ)
    light_mass: float  #: a broken node of mass f_min on its own stiffness (≤ elastic)
    phi_substeps: int = 1

    @property
    def mechanical(self) -> float:
        return min(self.elastic, self.light_mass)

    @property
    def diffusion_substepped(self) -> float:
        return self.diffusion * self.phi_substeps

    @property
    def dt_max(self) -> float:
        return min(self.mechanical, self.diffusion_substepped)

    def as_dict(self) -> dict:
        return {"elastic": self.elastic, "diffusion": self.diffusion, "light_mass": self.light_mass,
                "phi_substeps": self.phi_substeps, "binding": self.binding(), "dt_max": self.dt_max}

    def binding(self) -> str:
        d = {"elastic": self.elastic, "diffusion": self.diffusion_substepped, "light_mass": self.light_mass}
        return min(d, key=d.get)


def elastic_states(strains) -> list[tuple[float, float, float, float]]:
    """The deformation gradients the elastic limit is evaluated at, for each y-strain s: the grips'
    F = diag(1, 1+s) and the laterally free F = diag(1/(1+s), 1+s) (J = 1) of material beside a free
    surface — crack faces and the tip region, where the stretched incompressible solid contracts in x
    and is stiffer along x than anywhere in the far field (C_xxxx = 1 + 3(1+s)² for the neo-Hookean)."""
    out = []
    for s in strains:
        out.append((1.0, 0.0, 0.0, 1.0 + s))
        if s > 0.0:
            out.append((1.0 / (1.0 + s), 0.0, 0.0, 1.0 + s))
    return out


def elastic_limit(energy: str | StrainEnergy, spacing: float, strains=(0.0,), j_min: float = 0.2,
                  c_b: float = math.sqrt(3.0)) -> float:
    """C_B/ω_max of intact material, minimised over the states of ``elastic_states(strains)``."""
    best = math.inf
    for F in elastic_states(strains):
        ax, ay = acoustic_matrices(tangent_modulus(energy, F, j_min))
        lam = max(_lam_max(ax), _lam_max(ay))
        best = min(best, c_b * spacing / (2.0 * math.sqrt(lam)))
    return best


def light_mass_limit(energy: str | StrainEnergy, spacing: float, f_min: float, strains=(0.0,), j_min: float = 0.2,
                     c_b: float = math.sqrt(3.0)) -> float:
    """C_B Δ √(f_min/λ_max(K)), K = ¾ (A(e_x) + A(e_y)) the own stiffness of a broken node beside intact
    material, minimised over the states of ``elastic_states(strains)``; 0 for a massless node."""
    if f_min <= 0.0:
        return 0.0
    best = math.inf
    for F in elastic_states(strains):
        ax, ay = acoustic_matrices(tangent_modulus(energy, F, j_min))
        lam = _lam_max(0.75 * (ax + ay))
        best = min(best, c_b * spacing * math.sqrt(f_min / lam))
    return best


def substeps_for(dt: float, diffusion: float, safety: float = SAFETY, step_max: float = PHI_STEP_MAX) -> int:
    """Fewest φ sub-steps k with dt/k ≤ safety × the diffusion limit and ≤ ``step_max``."""
    return max(1, math.ceil(dt / min(safety * diffusion, step_max) * (1.0 - 1e-12)))
