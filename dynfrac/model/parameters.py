"""Model parameters in the paper's dimensionless units and what follows from them.

Units: length ξ, energy density μ, mass density ρ = 1, so c_s = 1 and time is
ξ/c_s. Inputs: e_c/μ (or Γ0/μξ), β = τ c_s/ξ, g_δ, J_min and the names of the
strain energy, degradation set and kinetic degradation. Derived:
κ = 2 e_c ξ², τ = β, χ = 1/(2 τ e_c), Γ0 = 4 e_c ξ ∫₀¹ √w dφ, and the explicit
stability limits of the scheme for a grid spacing Δ.
"""
from __future__ import annotations

import math
from dataclasses import InitVar, dataclass, field
from functools import lru_cache

import numpy as np
from scipy.integrate import quad

from .degradation import DEGRADATIONS, KINETICS
from .energies import ENERGIES
from .stability import SAFETY, auto_fraction, StabilityLimits, elastic_limit, light_mass_limit, substeps_for


#: Smallest g_δ accepted for kinetic 'g_delta': below it broken nodes blow up whatever Δt
#: (validation/vanishing_mass.md: g_δ ≤ 3e-4 diverged at every Δt from 9e-5 to 3.2e-3).
G_DELTA_MIN = 1e-3


class ParameterError(ValueError):
    """An invalid model or numerical parameter; ``field`` names it."""

    def __init__(self, field_name: str, message: str):
        super().__init__(f"{field_name}: {message}")
        self.field = field_name


def _require(cond: bool, field_name: str, message: str) -> None:
    if not cond:
        raise ParameterError(field_name, message)


@lru_cache(maxsize=None)
def sqrt_w_integral(degradation: str) -> float:
    """∫₀¹ √w(φ) dφ by adaptive quadrature of the set's own w (KKL: 0.7165753…)."""
    fn = DEGRADATIONS[degradation].fn.py_func
    val, _ = quad(lambda p: math.sqrt(max(fn(p)[2], 0.0)), 0.0, 1.0, epsabs=1e-13, epsrel=1e-12)
    return val


@lru_cache(maxsize=None)
def beeman_stability_constant() -> float:
    """Largest ω Δt for which the modified Beeman scheme is stable on ẍ = −ω² x.

    Found by bisection on the spectral radius of the scheme's amplification
    matrix acting on (x_n, v_n Δt, a_{n−1} Δt²).
    """

    def radius(w: float) -> float:
        w2 = w * w
        # a_n = -w2 x ; x' = x + v + (4 a_n - a_prev)/6 ; at = -w2 x' ;
        # v' = v + (5 at + 8 a_n - a_prev)/12 ; a_prev' = a_n   (units dt = 1)
        M = np.zeros((3, 3))
        xr = np.array([1.0 - 4.0 * w2 / 6.0, 1.0, -1.0 / 6.0])
        an = np.array([-w2, 0.0, 0.0])
        at = -w2 * xr
        vr = np.array([0.0, 1.0, 0.0]) + (5.0 * at + 8.0 * an - np.array([0, 0, 1.0])) / 12.0
        M[0], M[1], M[2] = xr, vr, an
        return max(abs(np.linalg.eigvals(M)))

    lo, hi = 0.1, 4.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if radius(mid) <= 1.0 + 1e-9:
            lo = mid
        else:
            hi = mid
    return lo


@dataclass(frozen=True)
class ModelParameters:
    """Validated model parameters (dimensionless).

    Give exactly one of ``e_c`` (e_c/μ) and ``gamma0`` (Γ0/μξ); the other is derived.

    With kinetic 'g_delta', g_δ below ``G_DELTA_MIN`` is refused here, on construction (a ParameterError
    naming ``model.g_delta``), whatever Δt or backend follows. ``allow_unstable_g_delta=True`` lifts that one
    check, for studies of the instability itself (validation/vanishing_mass.py, the light-mass limit's
    tests); a configuration never sets it. It is not a parameter of the model (not compared, not in
    ``as_dict``) and ``dataclasses.replace`` does not carry it over.
    """

    energy: str = "neo-hookean"
    degradation: str = "kkl"
    kinetic: str = "g_delta"
    e_c: float | None = None
    gamma0: float | None = None
    beta: float = 0.28
    g_delta: float = 1e-2
    j_min: float = 0.2
    _ec: float = field(init=False, repr=False, default=0.0)
    allow_unstable_g_delta: InitVar[bool] = False

    def __post_init__(self, allow_unstable_g_delta: bool = False):
        _require(self.energy in ENERGIES, "model.energy", f"must be one of {sorted(ENERGIES)}, got {self.energy!r}")
        _require(
            self.degradation in DEGRADATIONS,
            "model.degradation",
            f"must be one of {sorted(DEGRADATIONS)}, got {self.degradation!r}",
        )
        _require(self.kinetic in KINETICS, "model.kinetic", f"must be one of {sorted(KINETICS)}, got {self.kinetic!r}")
        if self.e_c is not None and self.gamma0 is not None:
            raise ParameterError("model.e_c", "give either e_c or gamma0, not both")
        if self.e_c is None and self.gamma0 is None:
            object.__setattr__(self, "e_c", 0.1)
        if self.e_c is not None:
            _require(_finite(self.e_c) and 0.0 < self.e_c <= 10.0, "model.e_c", f"must be in (0, 10], got {self.e_c}")
            ec = float(self.e_c)
        else:
            _require(
                _finite(self.gamma0) and 0.0 < self.gamma0 <= 40.0,
                "model.gamma0",
                f"must be in (0, 40], got {self.gamma0}",
            )
            ec = float(self.gamma0) / (4.0 * sqrt_w_integral(self.degradation))
        object.__setattr__(self, "_ec", ec)
        _require(_finite(self.beta) and 0.0 < self.beta <= 1e3, "model.beta", f"must be in (0, 1000], got {self.beta}")
        _require(
            _finite(self.g_delta) and 0.0 <= self.g_delta <= 1e3,
            "model.g_delta",
            f"must be in [0, 1000], got {self.g_delta}",
        )
        if self.kinetic == "g_delta" and self.g_delta < G_DELTA_MIN and not allow_unstable_g_delta:
            raise ParameterError(
                "model.g_delta",
                f"{self.g_delta:g} is unstable at any time step: must be ≥ {G_DELTA_MIN:g} with kinetic 'g_delta' "
                "(nearly massless broken nodes diverge; see validation/vanishing_mass.md)",
            )
        _require(_finite(self.j_min) and 0.0 < self.j_min < 1.0, "model.j_min", f"must be in (0, 1), got {self.j_min}")

    # --- derived quantities -------------------------------------------------
    @property
    def ec(self) -> float:
        """e_c/μ."""
        return self._ec

    @property
    def kappa(self) -> float:
        """κ = 2 e_c ξ² (so that ξ = √(κ/2e_c) = 1)."""
        return 2.0 * self._ec

    @property
    def tau(self) -> float:
        """τ = β ξ/c_s."""
        return float(self.beta)

    @property
    def chi(self) -> float:
        """χ = 1/(2 τ e_c)."""
        return 1.0 / (2.0 * self.tau * self._ec)

    @property
    def Gamma0(self) -> float:
        """Γ0/μξ = 4 e_c ∫₀¹ √w dφ."""
        return 4.0 * self._ec * sqrt_w_integral(self.degradation)

    @property
    def c_d(self) -> float:
        return ENERGIES[self.energy].c_d

    @property
    def mass_floor(self) -> float:
        """min f over φ ∈ [0, 1]."""
        return KINETICS[self.kinetic].floor(self.g_delta)

    def stability_limits(self, spacing: float, strain: float = 0.0, phi_substeps: int = 1) -> StabilityLimits:
        """Explicit stability limits on Δt for grid spacing Δ = ``spacing`` (ξ).

        ``strain``: the far field's uniaxial y-strain 2δ_y/H (the elastic and light-mass limits are
        the smaller of the unstrained and the strained ones); ``phi_substeps``: φ sub-steps per step
        (the diffusion limit applies to Δt/phi_substeps). See ``dynfrac.model.stability``.
        """
        strains = (0.0, float(strain)) if strain else (0.0,)
        elastic = elastic_limit(self.energy, spacing, strains, self.j_min, beeman_stability_constant())
        diffusion = spacing * spacing / (4.0 * self.chi * self.kappa)
        light = min(elastic, light_mass_limit(self.energy, spacing, self.mass_floor, strains, self.j_min,
                                              beeman_stability_constant()))
        return StabilityLimits(elastic, diffusion, light, int(phi_substeps))

    def auto_time_step(self, spacing: float, strain: float = 0.0) -> tuple[float, int]:
        """(Δt, φ sub-steps) chosen by ``time.dt = "auto"``: ``auto_fraction(energy)`` × the mechanical limit
        (elastic, light mass), with enough φ sub-steps that Δt/k is within ``SAFETY`` × the diffusion
        limit and ``PHI_STEP_MAX`` (validation/time_step.md)."""
        lim = self.stability_limits(spacing, strain)
        if not lim.mechanical > 0.0:
            raise ParameterError("time.dt", "no explicit time step is stable: the light-mass limit is 0 (kinetic 'g' "
                                            "makes broken nodes massless); use kinetic = 'g_delta'")
        dt = auto_fraction(self.energy) * lim.mechanical
        return dt, substeps_for(dt, lim.diffusion)

    def check_time_step(self, dt: float, spacing: float, safety: float = SAFETY, strain: float = 0.0,
                        phi_substeps: int = 1) -> StabilityLimits:
        """Raise ParameterError naming ``time.dt`` if dt exceeds safety × the smallest limit."""
        _require(_finite(spacing) and 0.0 < spacing <= 5.0, "grid.spacing", f"must be in (0, 5], got {spacing}")
        _require(isinstance(phi_substeps, (int, np.integer)) and 1 <= phi_substeps <= 1000, "time.phi_substeps",
                 f"must be an integer in [1, 1000], got {phi_substeps!r}")
        lim = self.stability_limits(spacing, strain, phi_substeps)
        _require(_finite(dt) and dt > 0.0, "time.dt", f"must be > 0, got {dt}")
        bound = safety * lim.dt_max
        if dt > bound:
            hint = ""
            if lim.binding() == "light_mass":
                hint = " (raise model.g_delta or use kinetic = 'g_delta')" if self.mass_floor < 0.75 else ""
            elif lim.binding() == "diffusion":
                hint = f" (or raise time.phi_substeps above {int(phi_substeps)}, or set it to \"auto\")"
            sub = f" with {int(phi_substeps)} φ sub-steps" if phi_substeps > 1 else ""
            raise ParameterError(
                "time.dt",
                f"{dt:g} is unstable: must be in (0, {bound:.3g}] "
                f"({safety:g} × the {lim.binding().replace('_', '-')} limit {lim.dt_max:.3g}{sub}; "
                f"elastic {lim.elastic:.3g}, diffusion {lim.diffusion_substepped:.3g}, light-mass {lim.light_mass:.3g})"
                + hint,
            )
        return lim  # g_δ ≥ G_DELTA_MIN (kinetic 'g_delta') was checked when the parameters were made

    def as_dict(self) -> dict:
        return {
            "energy": self.energy,
            "degradation": self.degradation,
            "kinetic": self.kinetic,
            "e_c": self._ec,
            "beta": self.beta,
            "g_delta": self.g_delta,
            "j_min": self.j_min,
            "kappa": self.kappa,
            "tau": self.tau,
            "chi": self.chi,
            "Gamma0": self.Gamma0,
        }


def _finite(x) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def uniaxial_energy_density(energy: str, strain: float, j_min: float = 0.2) -> float:
    """e(F = diag(1, 1 + strain)): uniaxial strain along y, no lateral strain (units μ)."""
    return ENERGIES[energy].energy.py_func(1.0, 0.0, 0.0, 1.0 + strain, j_min)


def delta_y_from_load(params: ModelParameters, height: float, w_over_gamma0: float) -> float:
    """Grip displacement δ_y with H·e(2δ_y/H) = (𝒲/Γ0)·Γ0, by bracketing root search."""
    from scipy.optimize import brentq

    target = w_over_gamma0 * params.Gamma0 / height
    f = lambda s: uniaxial_energy_density(params.energy, s, params.j_min) - target  # noqa: E731
    hi = 1e-3
    while f(hi) < 0.0:
        hi *= 2.0
        if hi > 10.0:
            raise ParameterError("loading.w_over_gamma0", "load too large for this energy")
    strain = brentq(f, 0.0, hi, xtol=1e-15, rtol=1e-14)
    return 0.5 * strain * height
