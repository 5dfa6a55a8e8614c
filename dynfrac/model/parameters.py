"""Model parameters in the paper's dimensionless units and what follows from them.

Units: length ξ, energy density μ, mass density ρ = 1, so c_s = 1 and time is
ξ/c_s. Inputs: e_c/μ (or Γ0/μξ), β = τ c_s/ξ, g_δ, J_min and the names of the
strain energy, degradation set and kinetic degradation. Derived:
κ = 2 e_c ξ², τ = β, χ = 1/(2 τ e_c), Γ0 = 4 e_c ξ ∫₀¹ √w dφ, and the explicit
stability limits of the scheme for a grid spacing Δ.

Every input's default, bounds, unit and meaning is written once, in :data:`MODEL_PARAMETERS` (one
:class:`ParamSpec` per key, in the order of the configuration's ``[model]`` table). The configuration's
``[model]`` section (``dynfrac.config.sections.ModelSection``) builds its fields from it, and
:class:`ModelParameters` takes its defaults and range checks from it; a configuration becomes
ModelParameters through :meth:`ModelParameters.from_config` only (``Config.model_params()`` calls it).
The registry entries the names stand for are resolved once, on construction, into
``ModelParameters.physics`` (:class:`Physics`).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import InitVar, dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from scipy.integrate import quad

from .degradation import DEGRADATIONS, KINETICS, MASSES, DegradationSet, Kinetic
from .energies import ENERGIES, StrainEnergy, strain_energy
from .stability import SAFETY, auto_fraction, StabilityLimits, elastic_limit, light_mass_limit, substeps_for


#: Smallest g_δ accepted for kinetic 'g_delta' with the paper's nodal mass: below it broken nodes blow up
#: whatever Δt (validation/vanishing_mass.md: g_δ ≤ 3e-4 diverged at every Δt from 9e-5 to 3.2e-3). With
#: ``mass = "element"`` the bound is ``MASSES["element"].g_delta_min`` (1e-4; validation/element_mass.md).
G_DELTA_MIN = MASSES["nodal"].g_delta_min


class ParameterError(ValueError):
    """An invalid model or numerical parameter; ``field`` names it."""

    def __init__(self, field_name: str, message: str):
        super().__init__(f"{field_name}: {message}")
        self.field = field_name


def _require(cond: bool, field_name: str, message: str) -> None:
    if not cond:
        raise ParameterError(field_name, message)


# --------------------------------------------------------------------------- the parameter table
@dataclass(frozen=True)
class ParamSpec:
    """One model parameter: its default, allowed values, unit and meaning (the one place they are written).

    A number has the bounds ``lo`` and ``hi`` (``lo_open``/``hi_open``: the bound itself excluded); a name has
    ``choices``, the registry it names an entry of. ``default_text`` is how the reference writes a default that
    is resolved later (``None`` → the default itself); ``exclusive_with`` names the other key of a mutually
    exclusive pair.
    """

    name: str
    default: Any
    doc: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = True
    hi_open: bool = False
    choices: Mapping[str, Any] | None = None
    default_text: str | None = None
    exclusive_with: str | None = None

    @property
    def key(self) -> str:
        """The dotted configuration key errors name, ``model.<name>``."""
        return f"model.{self.name}"

    def constraints(self) -> dict[str, float]:
        """The bounds as pydantic constraints (``gt``/``ge``, ``lt``/``le``)."""
        out: dict[str, float] = {}
        if self.lo is not None:
            out["gt" if self.lo_open else "ge"] = self.lo
        if self.hi is not None:
            out["lt" if self.hi_open else "le"] = self.hi
        return out

    def interval(self) -> str:
        """The bounds as an interval, ``(0, 10]``."""
        return (f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}")

    def contains(self, value) -> bool:
        """``value`` is a finite number within the bounds."""
        if not _finite(value):
            return False
        above = self.lo is None or (self.lo < value if self.lo_open else self.lo <= value)
        return above and (self.hi is None or (value < self.hi if self.hi_open else value <= self.hi))

    def check(self, value) -> None:
        """Raise a ParameterError naming the key unless ``value`` is within the bounds."""
        _require(self.contains(value), self.key, f"must be in {self.interval()}, got {value}")

    def check_choice(self, value) -> None:
        """Raise a ParameterError naming the key unless ``value`` names an entry of ``choices``."""
        _require(value in self.choices, self.key, f"must be one of {sorted(self.choices)}, got {value!r}")


#: e_c/μ when neither e_c nor gamma0 is given
DEFAULT_E_C = 0.1

#: Every model parameter, in the order of the configuration's [model] table (config.toml, the reference).
MODEL_PARAMETERS: dict[str, ParamSpec] = {s.name: s for s in (
    ParamSpec(
        "energy", "neo-hookean",
        "Strain energy: 'neo-hookean' (2D incompressible, J_min-regularised) or 'linear' "
        "(linear elastic, ℓ = 0, c_d = 2 c_s).",
        choices=ENERGIES,
    ),
    ParamSpec(
        "degradation", "kkl",
        "Degradation set: 'kkl' (g = 4φ³ − 3φ⁴, w = 1 − g) or 'modified' (g = φ⁴, w = 1 − φ).",
        choices=DEGRADATIONS,
    ),
    ParamSpec(
        "kinetic", "g_delta",
        "Kinetic (mass) degradation f(φ): 'g' (f = g, c_pz = c_s), 'one' (f = 1) or "
        "'g_delta' (f = (g + g_δ)/(1 + g_δ)).",
        choices=KINETICS,
    ),
    ParamSpec(
        "mass", "nodal",
        "Where the mass factor is evaluated: 'nodal' (f(φ_n) at each node, the paper's scheme) or 'element' "
        "(f of the mean g_e of the node's four elements, consistent with its stiffness: runs g_δ down to 1e-4; "
        "every backend).",
        choices=MASSES,
    ),
    ParamSpec(
        "g_delta", 1e-2,
        "g_δ of the 'g_delta' kinetic degradation (mass floor g_δ/(1+g_δ)); values below 1e-3 (1e-4 with "
        "mass = 'element') diverge at any dt and are refused.",
        lo=0.0, hi=1000.0, lo_open=False,
    ),
    ParamSpec(
        "e_c", None,
        "Threshold energy density e_c/μ. Give e_c or gamma0, not both.",
        unit="μ", lo=0.0, hi=10.0,
        default_text=f"{DEFAULT_E_C:g} (unless gamma0 is given)", exclusive_with="gamma0",
    ),
    ParamSpec(
        "gamma0", None,
        "Fracture energy Γ0/μξ = 4 e_c ∫₀¹√w dφ (KKL: e_c = 0.1 ↔ 0.2866). Give e_c or gamma0, not both.",
        unit="μξ", lo=0.0, hi=40.0,
        default_text="derived from e_c", exclusive_with="e_c",
    ),
    ParamSpec("beta", 0.28, "Dissipation time β = τ c_s/ξ.", unit="ξ/c_s", lo=0.0, hi=1000.0),
    ParamSpec(
        "j_min", 0.2, "J_min of the neo-Hookean regularisation (1/J² replaced below J_min).",
        lo=0.0, hi=1.0, hi_open=True,
    ),
)}


@dataclass(frozen=True)
class Physics:
    """The registry entries a :class:`ModelParameters` names, resolved once when it is made."""

    energy: StrainEnergy  #: ``ENERGIES[params.energy]``
    degradation: DegradationSet  #: ``DEGRADATIONS[params.degradation]``
    kinetic: Kinetic  #: ``KINETICS[params.kinetic]``

    @classmethod
    def resolve(cls, energy: str, degradation: str, kinetic: str) -> "Physics":
        return cls(ENERGIES[energy], DEGRADATIONS[degradation], KINETICS[kinetic])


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


_P = MODEL_PARAMETERS
_CHOICES = tuple(s for s in MODEL_PARAMETERS.values() if s.choices is not None)


@dataclass(frozen=True)
class ModelParameters:
    """Validated model parameters (dimensionless); defaults and bounds from :data:`MODEL_PARAMETERS`.

    Give exactly one of ``e_c`` (e_c/μ) and ``gamma0`` (Γ0/μξ); the other is derived. From a configuration:
    :meth:`from_config`. ``physics`` (an attribute, not a dataclass field) holds the registry entries the
    names stand for (:class:`Physics`), resolved on construction; the names themselves stay the parameters
    (compared, hashed, keyed on by the kernel caches).

    With kinetic 'g_delta', g_δ below ``G_DELTA_MIN`` is refused here, on construction (a ParameterError
    naming ``model.g_delta``), whatever Δt or backend follows. ``allow_unstable_g_delta=True`` lifts that one
    check, for studies of the instability itself (validation/vanishing_mass.py, the light-mass limit's
    tests); a configuration never sets it. It is not a parameter of the model (not compared, not in
    ``as_dict``) and ``dataclasses.replace`` does not carry it over.
    """

    energy: str = _P["energy"].default
    degradation: str = _P["degradation"].default
    kinetic: str = _P["kinetic"].default
    mass: str = _P["mass"].default
    e_c: float | None = _P["e_c"].default
    gamma0: float | None = _P["gamma0"].default
    beta: float = _P["beta"].default
    g_delta: float = _P["g_delta"].default
    j_min: float = _P["j_min"].default
    _ec: float = field(init=False, repr=False, default=0.0)
    allow_unstable_g_delta: InitVar[bool] = False

    @classmethod
    def from_config(cls, model) -> "ModelParameters":
        """The parameters of a configuration's [model] section (``dynfrac.config.ModelSection``, or any object
        with the attributes named in :data:`MODEL_PARAMETERS`): the one way from a configuration to
        ModelParameters (``Config.model_params()`` calls it)."""
        return cls(**{name: getattr(model, name) for name in MODEL_PARAMETERS})

    def __post_init__(self, allow_unstable_g_delta: bool = False):
        for spec in _CHOICES:  # energy, degradation, kinetic
            spec.check_choice(getattr(self, spec.name))
        object.__setattr__(self, "physics", Physics.resolve(self.energy, self.degradation, self.kinetic))
        if self.e_c is not None and self.gamma0 is not None:
            raise ParameterError("model.e_c", "give either e_c or gamma0, not both")
        if self.e_c is None and self.gamma0 is None:
            object.__setattr__(self, "e_c", DEFAULT_E_C)
        if self.e_c is not None:
            _P["e_c"].check(self.e_c)
            ec = float(self.e_c)
        else:
            _P["gamma0"].check(self.gamma0)
            ec = float(self.gamma0) / (4.0 * sqrt_w_integral(self.degradation))
        object.__setattr__(self, "_ec", ec)
        _P["beta"].check(self.beta)
        _P["g_delta"].check(self.g_delta)
        gd_min = MASSES[self.mass].g_delta_min
        if self.kinetic == "g_delta" and self.g_delta < gd_min and not allow_unstable_g_delta:
            raise ParameterError(
                "model.g_delta",
                f"{self.g_delta:g} is unstable at any time step: must be ≥ {gd_min:g} with kinetic 'g_delta' and "
                f"mass '{self.mass}' (nearly massless broken nodes diverge; see validation/"
                f"{'vanishing_mass' if self.mass == 'nodal' else 'element_mass'}.md)",
            )
        if self.mass == "element" and self.kinetic == "g" and not allow_unstable_g_delta:
            raise ParameterError("model.mass", "'element' with kinetic 'g' (no mass floor) diverges "
                                               "(validation/element_mass.md); use kinetic 'g_delta' with g_delta ≥ "
                                               f"{gd_min:g}")
        _P["j_min"].check(self.j_min)

    # pickling: ``physics`` holds functions (lambdas among them) that do not pickle; it is resolved again
    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("physics", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        object.__setattr__(self, "physics", Physics.resolve(self.energy, self.degradation, self.kinetic))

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
        return self.physics.energy.c_d

    @property
    def mass_floor(self) -> float:
        """min f over φ ∈ [0, 1]."""
        return self.physics.kinetic.floor(self.g_delta)

    def stability_limits(self, spacing: float, strain: float = 0.0, phi_substeps: int = 1) -> StabilityLimits:
        """Explicit stability limits on Δt for grid spacing Δ = ``spacing`` (ξ).

        ``strain``: the far field's uniaxial y-strain 2δ_y/H (the elastic and light-mass limits are
        the smaller of the unstrained and the strained ones); ``phi_substeps``: φ sub-steps per step
        (the diffusion limit applies to Δt/phi_substeps). See ``dynfrac.model.stability``.
        """
        strains = (0.0, float(strain)) if strain else (0.0,)
        elastic = elastic_limit(self.physics.energy, spacing, strains, self.j_min, beeman_stability_constant())
        diffusion = spacing * spacing / (4.0 * self.chi * self.kappa)
        # The element mass takes the nodal light-mass limit too. Its linear lattice is as stable as the intact one
        # (a node's mass and stiffness vanish together), but the broken nodes of the crack's band, flung by
        # momentum conservation as their mass drops, need the step resolved as for the nodal mass: at g_δ = 1e-3
        # the KKL H = 60 and 100ξ strips at 𝒲/Γ0 = 2.5 passed the 50 c_s runaway guard at 3.1× this limit's
        # auto Δt and ran at 1× (validation/element_mass.md).
        light = min(elastic, light_mass_limit(self.physics.energy, spacing, self.mass_floor, strains,
                                              self.j_min, beeman_stability_constant()))
        return StabilityLimits(elastic, diffusion, light, int(phi_substeps))

    def auto_time_step(self, spacing: float, strain: float = 0.0) -> tuple[float, int]:
        """(Δt, φ sub-steps) chosen by ``time.dt = "auto"``: ``auto_fraction(energy, mass, mass floor, degradation)`` × the mechanical limit
        (elastic, light mass), with enough φ sub-steps that Δt/k is within ``SAFETY`` × the diffusion
        limit and ``PHI_STEP_MAX`` (validation/time_step.md)."""
        lim = self.stability_limits(spacing, strain)
        if not lim.mechanical > 0.0:
            raise ParameterError("time.dt", "no explicit time step is stable: the light-mass limit is 0 (kinetic 'g' "
                                            "makes broken nodes massless); use kinetic = 'g_delta'")
        dt = auto_fraction(self.energy, self.mass, self.mass_floor, self.degradation) * lim.mechanical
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
        if self.mass == "element":  # its light-mass limit is the auto step's rule, not a linear stability bound
            bound = safety * min(lim.elastic, lim.diffusion_substepped)
        if dt > bound:
            hint = ""
            if self.mass == "element":
                which = "elastic" if lim.elastic <= lim.diffusion_substepped else "diffusion"
                raise ParameterError("time.dt", f"{dt:g} is unstable: must be in (0, {bound:.3g}] ({safety:g} × the "
                                                f"{which} limit; mass 'element': elastic {lim.elastic:.3g}, diffusion "
                                                f"{lim.diffusion_substepped:.3g})")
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
            "mass": self.mass,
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


def uniaxial_energy_density(energy: str | StrainEnergy, strain: float, j_min: float = 0.2) -> float:
    """e(F = diag(1, 1 + strain)): uniaxial strain along y, no lateral strain (units μ); ``energy``: a name in
    ``ENERGIES`` or its entry."""
    return strain_energy(energy).energy.py_func(1.0, 0.0, 0.0, 1.0 + strain, j_min)


def delta_y_from_load(params: ModelParameters, height: float, w_over_gamma0: float) -> float:
    """Grip displacement δ_y with H·e(2δ_y/H) = (𝒲/Γ0)·Γ0, by bracketing root search."""
    from scipy.optimize import brentq

    target = w_over_gamma0 * params.Gamma0 / height
    f = lambda s: uniaxial_energy_density(params.physics.energy, s, params.j_min) - target  # noqa: E731
    hi = 1e-3
    while f(hi) < 0.0:
        hi *= 2.0
        if hi > 10.0:
            raise ParameterError("loading.w_over_gamma0", "load too large for this energy")
    strain = brentq(f, 0.0, hi, xtol=1e-15, rtol=1e-14)
    return 0.5 * strain * height
