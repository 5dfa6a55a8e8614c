"""Run configuration: a validated, documented, hashable TOML file.

A configuration is a TOML document with the sections ``[model]``, ``[grid]``,
``[loading]``, ``[time]``, ``[setup]``, ``[damping]``, ``[run]`` and
``[output]``; every key is optional and every section may be omitted, so an
empty file (or ``Config()``) is the embedded default run: a small strip
H = 40ξ, W = 80ξ at 𝒲/Γ0 = 2 that accelerates to ≈ 0.9 c_s in ≈ 10^4 steps (time.dt = "auto").
``describe_config()`` renders the full key reference (also in the README).

Loading never raises anything but :class:`ConfigError`, whose message is one
line naming the dotted key, what is wrong and what is allowed, e.g.
``grid.spacing: must be > 0 and ≤ 5, got -1``.

Resolution. Keys whose default depends on other keys are filled in at
validation time, so a validated :class:`Config` is fully explicit:
``model.e_c`` (0.1 unless ``model.gamma0`` is given), ``loading.w_over_gamma0``
(2.0 unless ``loading.delta_y`` is given), ``setup.crack_length`` (strip:
width/2; centred: 0.1·width) and ``setup.treadmill`` (strip: true; centred:
false). ``config_to_toml`` writes this resolved form; loading it gives an equal
``Config`` (and the same :func:`config_hash`). One exception: ``output.fields_every = "auto"``
stays "auto" in the Config (and the hash): its value depends on the stopping rules, which the hash
leaves out so that a run can be extended; :meth:`Config.fields_interval` computes it, and the run
fixes it when it starts (kept in its checkpoints, recorded in summary.json and fields.zarr).

Overrides (``--set section.key=value``) are parsed with TOML value syntax
(``1e-3``, ``true``, ``"text"``), falling back to the bare text as a string
(so ``--set run.backend=cuda`` works). Overriding one of the mutually
exclusive pairs (``model.e_c``/``model.gamma0``, ``loading.w_over_gamma0``/
``loading.delta_y``) removes the other one from the base document.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, ClassVar, Literal

import annotated_types
import tomli_w
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator, model_validator
from pydantic_core import PydanticCustomError

__all__ = [
    "ConfigError",
    "Config",
    "ModelSection",
    "GridSection",
    "LoadingSection",
    "TimeSection",
    "SetupSection",
    "DampingSection",
    "RunSection",
    "OutputSection",
    "SECTIONS",
    "HASH_EXCLUDED_KEYS",
    "load_config",
    "config_from_dict",
    "config_from_toml",
    "with_overrides",
    "parse_override",
    "config_to_dict",
    "config_to_toml",
    "config_hash",
    "diff_configs",
    "describe_config",
]

#: Keys left out of :func:`config_hash`: they do not change the computed
#: trajectory nor any recorded value at a given step, so changing them must not
#: make a checkpoint incompatible (e.g. extending a run by raising a stopping
#: limit, or resuming on a machine with a different core count).
HASH_EXCLUDED_KEYS: frozenset[str] = frozenset(
    {
        "run.progress",  # progress bar only
        "run.wall_clock_limit",  # when this process stops, not what it computes
        "run.threads",  # parallelism; kernels are deterministic per step
        "output.figures",  # post-processing only
        "run.max_distance",  # stopping rules: where the run ends, not its trajectory
        "run.max_time",
        "run.max_steps",
        "run.stop_after_split",
        "output.checkpoint_every",  # checkpoint cadence / retention
        "output.checkpoint_wall_seconds",
        "output.keep_checkpoints",
    }
)

_MAX_NODES_PER_SIDE = 1_000_000

#: output.fields_every = "auto": about this many snapshots over the expected run …
AUTO_SNAPSHOTS = 20
#: … whose length is estimated from run.max_distance at this crack speed (c_s)
EXPECTED_SPEED = 0.8


# --------------------------------------------------------------------------- errors
class ConfigError(Exception):
    """An invalid configuration. ``str(err)`` is one line: ``key: problem``.

    Attributes: ``key`` (dotted key, section name or file name), ``problem``
    (the message after the key) and ``errors`` (all ``(key, problem)`` pairs
    found; the message shows the first and counts the rest).
    """

    def __init__(self, key: str, problem: str, errors: list[tuple[str, str]] | None = None):
        key = _key_text(key)
        self.key = key
        self.problem = _one_line(problem)
        self.errors = [(_key_text(k), _one_line(p)) for k, p in errors] if errors else [(key, self.problem)]
        msg = f"{key}: {self.problem}"
        if len(self.errors) > 1:
            others = ", ".join(k for k, _ in self.errors[1:4])
            more = "…" if len(self.errors) > 4 else ""
            msg += f" (and {len(self.errors) - 1} more problem(s): {others}{more})"
        super().__init__(msg)

    def __reduce__(self):  # picklable across processes (sweeps)
        return (type(self), (self.key, self.problem, self.errors))


def _key_text(key) -> str:
    """A key as printed: as is if printable, else its repr (keeps messages on one line)."""
    key = str(key)
    return key if key and key.isprintable() and key == key.strip() else repr(key)


def _one_line(s: str) -> str:
    return " ".join(str(s).split())


# --------------------------------------------------------------------------- registries
def _registry(name: str) -> list[str]:
    from dynfrac.model import DEGRADATIONS, ENERGIES, KINETICS

    return sorted({"energy": ENERGIES, "degradation": DEGRADATIONS, "kinetic": KINETICS}[name])


def _check_choice(value: str, registry: str) -> str:
    choices = _registry(registry)
    if value not in choices:
        raise PydanticCustomError("choice_error", "not a known choice")
    return value


# --------------------------------------------------------------------------- field helper
def _f(default: Any, description: str, *, units: str = "", default_text: str | None = None, **constraints):
    """A Field with its description, units and (for the reference) default text."""
    extra = {"units": units}
    if default_text is not None:
        extra["default_text"] = default_text
    return Field(default, description=description, json_schema_extra=extra, **constraints)


_BASE_CONFIG = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class _Section(BaseModel):
    model_config = _BASE_CONFIG
    section: ClassVar[str] = ""

    # No custom __init__ here: pydantic would call it for nested validation and
    # stop at the first bad section. Validate through Config (→ ConfigError);
    # a section built on its own raises pydantic's ValidationError.

    def _set(self, name: str, value) -> None:
        # resolution inside validators of a frozen model
        self.__dict__[name] = value


# --------------------------------------------------------------------------- sections
class ModelSection(_Section):
    """[model] — the physics (dynfrac.model)."""

    section: ClassVar[str] = "model"

    energy: str = _f(
        "neo-hookean",
        "Strain energy: 'neo-hookean' (2D incompressible, J_min-regularised) or 'linear' "
        "(linear elastic, ℓ = 0, c_d = 2 c_s).",
    )
    degradation: str = _f(
        "kkl", "Degradation set: 'kkl' (g = 4φ³ − 3φ⁴, w = 1 − g) or 'modified' (g = φ⁴, w = 1 − φ)."
    )
    kinetic: str = _f(
        "g_delta",
        "Kinetic (mass) degradation f(φ): 'g' (f = g, c_pz = c_s), 'one' (f = 1) or "
        "'g_delta' (f = (g + g_δ)/(1 + g_δ)).",
    )
    g_delta: float = _f(1e-2, "g_δ of the 'g_delta' kinetic degradation (mass floor g_δ/(1+g_δ)); values below 1e-3 diverge at any dt and are refused.", ge=0.0, le=1000.0)
    e_c: float | None = _f(
        None,
        "Threshold energy density e_c/μ. Give e_c or gamma0, not both.",
        units="μ",
        default_text="0.1 (unless gamma0 is given)",
        gt=0.0,
        le=10.0,
    )
    gamma0: float | None = _f(
        None,
        "Fracture energy Γ0/μξ = 4 e_c ∫₀¹√w dφ (KKL: e_c = 0.1 ↔ 0.2866). Give e_c or gamma0, not both.",
        units="μξ",
        default_text="derived from e_c",
        gt=0.0,
        le=40.0,
    )
    beta: float = _f(0.28, "Dissipation time β = τ c_s/ξ.", units="ξ/c_s", gt=0.0, le=1000.0)
    j_min: float = _f(0.2, "J_min of the neo-Hookean regularisation (1/J² replaced below J_min).", gt=0.0, lt=1.0)

    @field_validator("energy", "degradation", "kinetic")
    @classmethod
    def _known_choice(cls, v: str, info):
        return _check_choice(v, info.field_name)

    @model_validator(mode="after")
    def _resolve(self):
        if self.e_c is None and self.gamma0 is None:
            self._set("e_c", 0.1)
        return self


class GridSection(_Section):
    """[grid] — the square grid."""

    section: ClassVar[str] = "grid"

    height: float = _f(40.0, "Strip height H (a whole multiple of spacing).", units="ξ", gt=0.0)
    width: float = _f(80.0, "Strip width W (a whole multiple of spacing).", units="ξ", gt=0.0)
    spacing: float = _f(0.2, "Grid spacing Δ.", units="ξ", gt=0.0, le=5.0)

    @property
    def nx(self) -> int:
        """Nodes along x: width/spacing + 1."""
        return int(round(self.width / self.spacing)) + 1

    @property
    def ny(self) -> int:
        """Nodes along y: height/spacing + 1."""
        return int(round(self.height / self.spacing)) + 1

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx), the array shape of every field."""
        return (self.ny, self.nx)


class LoadingSection(_Section):
    """[loading] — the grip displacement, given as 𝒲/Γ0 or δ_y (exactly one)."""

    section: ClassVar[str] = "loading"

    w_over_gamma0: float | None = _f(
        None,
        "Stored energy per unit crack advance over Γ0, 𝒲/Γ0 with 𝒲 = H·e(2δ_y/H). Give this or delta_y.",
        default_text="2.0 (unless delta_y is given)",
        gt=0.0,
    )
    delta_y: float | None = _f(
        None,
        "Grip displacement δ_y: u_y(±H/2) = ±δ_y. Give this or w_over_gamma0.",
        units="ξ",
        default_text="derived from w_over_gamma0",
        gt=0.0,
    )

    @model_validator(mode="after")
    def _resolve(self):
        if self.w_over_gamma0 is not None and self.delta_y is not None:
            raise ConfigError("loading.delta_y", "give either loading.w_over_gamma0 or loading.delta_y, not both")
        if self.w_over_gamma0 is None and self.delta_y is None:
            self._set("w_over_gamma0", 2.0)
        return self


class TimeSection(_Section):
    """[time] — the explicit time step."""

    section: ClassVar[str] = "time"

    dt: float | Literal["auto"] = _f(
        "auto",
        "Time step Δt, or \"auto\": 0.9 × the smaller mechanical limit (elastic CFL of the intact lattice, "
        "unstrained and at the grips' strain; light mass of a broken node on its own stiffness), validated in "
        "validation/time_step.md. A number must be ≤ 0.9 × every limit (diffusion: of Δt/time.phi_substeps); "
        "checked at load time. The paper's scheme is 8e-4 with phi_substeps = 1.",
        units="ξ/c_s",
        default_text="auto",
    )
    phi_substeps: int | Literal["auto"] = _f(
        "auto",
        "Forward-Euler φ sub-steps per step on the damaged rows (u, v frozen), so that Δt is not bound by the "
        "phase-field diffusion limit βΔ²/4; \"auto\": the fewest with Δt/k ≤ 0.9 × that limit.",
        default_text="auto",
    )

    @field_validator("dt")
    @classmethod
    def _dt_positive(cls, v):
        if v != "auto" and not (isinstance(v, float) and v > 0.0):
            raise PydanticCustomError("dt", 'must be > 0 or "auto", got {v}', {"v": repr(v)})
        return v

    @field_validator("phi_substeps")
    @classmethod
    def _substeps_range(cls, v):
        if v != "auto" and not (isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 1000):
            raise PydanticCustomError("substeps", 'must be an integer in [1, 1000] or "auto", got {v}', {"v": repr(v)})
        return v


class SetupSection(_Section):
    """[setup] — the initial and boundary conditions."""

    section: ClassVar[str] = "setup"

    kind: Literal["strip", "centered"] = _f(
        "strip",
        "'strip': mode-I strip with an edge crack and treadmill; 'centered': centred seed crack "
        "growing both ways (J-integral).",
    )
    crack_length: float | None = _f(
        None,
        "Initial crack: strip — length of the edge crack from the left edge (< width); centered — "
        "seed half-length (< width/2).",
        units="ξ",
        default_text="strip: width/2; centered: 0.1·width",
        gt=0.0,
    )
    crack_width: float = _f(1.0, "Half-width of the initial φ profile across the crack.", units="ξ", gt=0.0)
    relax_tol: float = _f(
        1e-8, "Relative residual max|∇·P|·Δ / |P_yy(far field)| at which the static relaxation of u stops.", gt=0.0, le=1e-2
    )
    relax_max_iter: int = _f(50, "Cap on the Newton iterations of the static relaxation.", ge=1)
    treadmill: bool | None = _f(
        None,
        "Keep the tip central by dropping the left column and appending an intact strained one "
        "(strip only).",
        default_text="strip: true; centered: false",
    )
    noise: float = _f(
        1e-6, "Amplitude of the random perturbation added to u to break mirror symmetry.", units="ξ", ge=0.0
    )
    seed: int = _f(0, "Seed of that perturbation's random generator.", ge=0)
    kick_time: float | None = _f(
        None,
        "Time of a one-off lateral kick of the tip: v_y += A·exp(−r²/2σ²) about the tip (even in y, so "
        "it breaks the mirror symmetry), applied at the first observation at or after this time.",
        units="ξ/c_s", default_text="unset (no kick)", ge=0.0,
    )
    kick_amplitude: float = _f(0.01, "Amplitude A of that kick (lateral velocity at the tip).", units="c_s",
                               gt=0.0, le=1.0)
    kick_radius: float = _f(2.0, "Gaussian radius σ of that kick.", units="ξ", gt=0.0)


class DampingSection(_Section):
    """[damping] — Kelvin damping ρ f η ∇²v that absorbs waves at the edges and behind the crack."""

    section: ClassVar[str] = "damping"

    eta: float = _f(0.05, "Kelvin damping strength η.", units="ξ c_s", ge=0.0, le=20.0)
    left_width: float = _f(10.0, "Damped band at the left edge (behind the crack).", units="ξ", ge=0.0)
    right_width: float = _f(5.0, "Damped band at the right edge.", units="ξ", ge=0.0)
    behind_tip: float = _f(
        20.0, "Damp columns more than this far behind the tip (0 = disabled).", units="ξ", ge=0.0
    )


class RunSection(_Section):
    """[run] — backend, precision and stopping rules."""

    section: ClassVar[str] = "run"

    backend: Literal["cpu", "reference", "cuda"] = _f(
        "cpu", "'cpu' (fused numba), 'reference' (vectorised NumPy) or 'cuda' (GPU)."
    )
    dtype: Literal["float64", "float32"] = _f("float64", "Floating-point precision of the fields.")
    threads: int = _f(0, "CPU threads (0 = all cores).", ge=0)
    max_distance: float = _f(1.5, "Stop when the crack has run this far, d/H.", units="H", gt=0.0)
    max_time: float | None = _f(None, "Stop at this simulated time (omit = no limit).", units="ξ/c_s", gt=0.0)
    max_steps: int | None = _f(None, "Stop after this many steps (omit = no limit).", ge=1)
    wall_clock_limit: float | None = _f(
        None, "Checkpoint and stop after this much wall-clock time (omit = no limit).", units="s", gt=0.0
    )
    stop_after_split: float | None = _f(
        None,
        "Stop once the crack has tip-split, its leading branch tip is this far past the split point and the "
        "next one at least half as far (checked every 1 ξ/c_s; ≥ 30 lets the analysis fit the branch angle over "
        "5–30 ξ; omit = never).",
        units="ξ",
        gt=0.0,
    )
    progress: bool = _f(True, "Show a progress bar.")


class OutputSection(_Section):
    """[output] — what is written to the run directory and how often."""

    section: ClassVar[str] = "output"

    timeseries_every: int = _f(100, "Steps between rows of timeseries.csv.", units="steps", ge=1)
    fields_every: float | Literal["auto"] = _f(
        "auto",
        "Simulated time between field snapshots in fields.zarr (0 = never), or \"auto\": the run's expected "
        "length / 20 (from run.max_time, run.max_steps and run.max_distance at 0.8 c_s, whichever ends it first; "
        "two significant digits, at least one time-series tick), fixed when the run starts. A snapshot of the "
        "final state is always added at the end of a run.",
        units="ξ/c_s",
        default_text="auto",
    )
    checkpoint_every: int = _f(5000, "Steps between checkpoints.", units="steps", ge=1)
    checkpoint_wall_seconds: float = _f(600.0, "Also checkpoint after this much wall-clock time.", units="s", gt=0.0)
    keep_checkpoints: int = _f(2, "Checkpoints kept (older ones are pruned).", ge=1)
    figures: bool = _f(True, "Write figures to figures/ at the end of the run.")

    @field_validator("fields_every")
    @classmethod
    def _fields_every_range(cls, v):
        if v != "auto" and not (isinstance(v, float) and v >= 0.0):
            raise PydanticCustomError("fields_every", 'must be ≥ 0 (0 = never) or "auto", got {v}', {"v": repr(v)})
        return v


SECTIONS: dict[str, type[_Section]] = {
    "model": ModelSection,
    "grid": GridSection,
    "loading": LoadingSection,
    "time": TimeSection,
    "setup": SetupSection,
    "damping": DampingSection,
    "run": RunSection,
    "output": OutputSection,
}

# mutually exclusive pairs: overriding one removes the other from the base document
_EXCLUSIVE = {
    ("model", "e_c"): "gamma0",
    ("model", "gamma0"): "e_c",
    ("loading", "w_over_gamma0"): "delta_y",
    ("loading", "delta_y"): "w_over_gamma0",
}


# --------------------------------------------------------------------------- the config
class Config(BaseModel):
    """A validated, fully resolved run configuration (see the module docstring).

    ``Config()`` is the default run; ``Config.model_validate(dict)`` and
    ``Config(**dict)`` validate a plain nested dict and raise :class:`ConfigError`.
    The model is frozen: derive changed configurations with :func:`with_overrides`.
    """

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)

    model: ModelSection = Field(default_factory=ModelSection, description="Model physics.")
    grid: GridSection = Field(default_factory=GridSection, description="Grid.")
    loading: LoadingSection = Field(default_factory=LoadingSection, description="Loading.")
    time: TimeSection = Field(default_factory=TimeSection, description="Time step.")
    setup: SetupSection = Field(default_factory=SetupSection, description="Setup.")
    damping: DampingSection = Field(default_factory=DampingSection, description="Damping.")
    run: RunSection = Field(default_factory=RunSection, description="Run control.")
    output: OutputSection = Field(default_factory=OutputSection, description="Output.")

    _source: dict = PrivateAttr(default_factory=dict)

    def __init__(self, /, **data):
        try:
            super().__init__(**data)
        except ValidationError as e:
            raise _from_validation_error(e) from None
        self._source = copy.deepcopy(data)

    @classmethod
    def model_validate_json(cls, json_data, *args, **kwargs) -> "Config":
        try:
            obj = json.loads(json_data)
        except ValueError as e:
            raise ConfigError("config", f"invalid JSON: {e}") from None
        return cls.model_validate(obj, *args, **kwargs)

    @classmethod
    def model_validate(cls, obj, *args, **kwargs) -> "Config":
        if isinstance(obj, Mapping):
            for k in obj:
                if not isinstance(k, str):
                    raise ConfigError(_key_text(k), f"unknown section (not a string); allowed sections: {', '.join(SECTIONS)}")
        try:
            cfg = super().model_validate(obj, *args, **kwargs)
        except ValidationError as e:
            raise _from_validation_error(e) from None
        if isinstance(obj, Mapping):
            cfg._source = copy.deepcopy(dict(obj))
        return cfg

    def __eq__(self, other) -> bool:
        """Equal resolved values (how a Config was written down does not matter)."""
        if not isinstance(other, Config):
            return NotImplemented
        return self.model_dump() == other.model_dump()

    def __hash__(self) -> int:
        return hash(_canonical(self, ()))

    # --- cross-field validation --------------------------------------------
    @model_validator(mode="after")
    def _cross_check(self):
        g = self.grid
        for name in ("height", "width"):
            length = getattr(g, name)
            ratio = length / g.spacing
            if not math.isfinite(ratio) or ratio > _MAX_NODES_PER_SIDE:
                raise ConfigError(
                    f"grid.{name}", f"too many nodes: {name}/spacing must be ≤ {_MAX_NODES_PER_SIDE}, got {ratio:.6g}"
                )
            if ratio < 2.0 - 1e-9:
                raise ConfigError(
                    f"grid.{name}", f"must be ≥ 2 × grid.spacing ({2 * g.spacing:g}) for at least 3 nodes, got {length!r}"
                )
            if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):  # rounding noise only
                raise ConfigError(
                    f"grid.{name}",
                    f"must be a whole multiple of grid.spacing ({g.spacing!r}), got {length!r} "
                    f"({name}/spacing = {ratio:.6g})",
                )

        s = self.setup
        W, H = g.width, g.height
        if s.kind == "strip":
            if s.crack_length is None:
                s._set("crack_length", 0.5 * W)
            elif not s.crack_length < W:
                raise ConfigError(
                    "setup.crack_length", f"must be > 0 and < grid.width ({W!r}) for the strip, got {s.crack_length!r}"
                )
            if s.treadmill is None:
                s._set("treadmill", True)
        else:
            if s.crack_length is None:
                s._set("crack_length", 0.1 * W)
            elif not s.crack_length < 0.5 * W:
                raise ConfigError(
                    "setup.crack_length",
                    f"must be > 0 and < grid.width/2 ({0.5 * W!r}) for the centered seed, got {s.crack_length!r}",
                )
            if s.treadmill is None:
                s._set("treadmill", False)
            elif s.treadmill:
                raise ConfigError(
                    "setup.treadmill", "only the strip setup has a treadmill: must be false or omitted for kind = 'centered'"
                )
        if not s.crack_width < 0.5 * H:
            raise ConfigError(
                "setup.crack_width", f"must be > 0 and < grid.height/2 ({0.5 * H!r}), got {s.crack_width!r}"
            )

        d = self.damping
        if not d.left_width + d.right_width < W:
            raise ConfigError(
                "damping.right_width",
                f"damping.left_width + damping.right_width must be < grid.width ({W!r}), "
                f"got {d.left_width!r} + {d.right_width!r}",
            )

        from dynfrac.model.parameters import ParameterError, delta_y_from_load

        try:
            params = self.model_params()
            params.stability_limits(g.spacing)
        except ParameterError as e:
            raise ConfigError(e.field, str(e).split(": ", 1)[-1]) from None
        except (ArithmeticError, ValueError) as e:  # e.g. e_c·β underflowing to 0
            m = self.model
            raise ConfigError(
                "model",
                f"derived quantities (κ, χ, stability limits) are not finite ({type(e).__name__}: {e}) for "
                f"e_c = {m.e_c!r}, gamma0 = {m.gamma0!r}, beta = {m.beta!r}; use values of ordinary magnitude",
            ) from None

        ld = self.loading
        if ld.delta_y is not None:
            if not ld.delta_y <= 5.0 * H:
                raise ConfigError(
                    "loading.delta_y", f"must be > 0 and ≤ 5 × grid.height ({5.0 * H!r}, strain 10), got {ld.delta_y!r}"
                )
        else:
            try:
                delta_y_from_load(params, H, ld.w_over_gamma0)
            except ParameterError as e:
                raise ConfigError(e.field, str(e).split(": ", 1)[-1] + f", got {ld.w_over_gamma0!r}") from None
            except (ValueError, ArithmeticError) as e:  # root search failure
                raise ConfigError("loading.w_over_gamma0", f"cannot find δ_y for this load ({e}), got {ld.w_over_gamma0!r}") from None
        self._resolve_time_step(params)
        self._warn_far_field_damage(params)
        return self

    def _warn_far_field_damage(self, params) -> None:
        """Log a warning (not an error) when the far field's e_strain damages intact material (modified set:
        e_strain > e_c/4; ``dynfrac.model.waves.far_field_damage_warning``)."""
        from dynfrac.model.waves import far_field_damage_warning

        try:
            msg = far_field_damage_warning(params, self.far_field_strain())
        except (ArithmeticError, ValueError):  # the load itself was checked above
            return
        if msg:
            import logging

            logging.getLogger("dynfrac.config").warning("configuration warning: %s", msg)

    def _resolve_time_step(self, params) -> None:
        """Fill in time.dt and time.phi_substeps where "auto", then check them against the limits."""
        from dynfrac.model.parameters import ParameterError
        from dynfrac.model.stability import substeps_for

        t, sp = self.time, self.grid.spacing
        try:
            strain = self.far_field_strain()
            if t.dt == "auto":
                t._set("dt", params.auto_time_step(sp, strain)[0])
            if t.phi_substeps == "auto":
                t._set("phi_substeps", substeps_for(t.dt, params.stability_limits(sp).diffusion))
            params.check_time_step(t.dt, sp, strain=strain, phi_substeps=t.phi_substeps)
        except ParameterError as e:
            raise ConfigError(e.field, str(e).split(": ", 1)[-1]) from None
        except (ArithmeticError, ValueError) as e:
            raise ConfigError("time.dt", f"cannot compute the stability limits ({type(e).__name__}: {e})") from None

    def far_field_strain(self) -> float:
        """The grips' uniaxial strain 2δ_y/H (the strained stability limits use it)."""
        return 2.0 * self.delta_y() / self.grid.height

    def time_step_report(self) -> dict:
        """Δt, φ sub-steps, every limit, the binding one and Δt as a fraction of it (for summary.json)."""
        lim = self.model_params().stability_limits(self.grid.spacing, self.far_field_strain(), self.time.phi_substeps)
        src = getattr(self, "_source", None) or {}
        given = (src.get("time") or {}).get("dt", "auto") if isinstance(src, Mapping) else "auto"
        from dynfrac.model.stability import auto_fraction

        out = {"dt": self.time.dt, "phi_substeps": self.time.phi_substeps,
               "rule": "auto" if given == "auto" else "given", **lim.as_dict(),
               "fraction_of_limit": self.time.dt / lim.dt_max,
               # the mechanical limit Δt is a fraction of ("auto": auto_fraction of it), and that fraction
               "chosen_by": "elastic" if lim.elastic <= lim.light_mass else "light_mass",
               "fraction_of_mechanical": self.time.dt / lim.mechanical}
        if out["rule"] == "auto":
            out["auto_fraction"] = auto_fraction(self.model.energy)
        return out

    def expected_run_time(self) -> float:
        """The simulated time the stopping rules are expected to give (ξ/c_s): the least of run.max_time,
        run.max_steps·Δt, run.max_distance·H and (without treadmill) the free length to the box's end, the
        last two at :data:`EXPECTED_SPEED`. A rough guide for output.fields_every = "auto" only."""
        r, g, s = self.run, self.grid, self.setup
        ends = [r.max_distance * g.height / EXPECTED_SPEED]
        if r.max_time is not None:
            ends.append(r.max_time)
        if r.max_steps is not None:
            ends.append(r.max_steps * self.time.dt)
        if not s.treadmill:
            free = (0.5 * g.width if s.kind == "centered" else g.width - 5.0) - s.crack_length
            ends.append(max(free, g.spacing) / EXPECTED_SPEED)
        return float(min(ends))

    def fields_interval(self) -> float:
        """output.fields_every in ξ/c_s: the given number, or for "auto" the expected run time / 20 to two
        significant digits, at least one time-series tick (output.timeseries_every·Δt). 0 = no snapshots."""
        fe = self.output.fields_every
        if fe != "auto":
            return float(fe)
        tick = self.output.timeseries_every * self.time.dt
        raw = self.expected_run_time() / AUTO_SNAPSHOTS
        nice = float(f"{raw:.2g}") if raw > 0 and math.isfinite(raw) else tick
        return max(nice, tick)

    # --- derived ------------------------------------------------------------
    def model_params(self):
        """The :class:`dynfrac.model.ModelParameters` of [model]."""
        from dynfrac.model.parameters import ModelParameters

        m = self.model
        return ModelParameters(
            energy=m.energy,
            degradation=m.degradation,
            kinetic=m.kinetic,
            e_c=m.e_c,
            gamma0=m.gamma0,
            beta=m.beta,
            g_delta=m.g_delta,
            j_min=m.j_min,
        )

    def delta_y(self) -> float:
        """Grip displacement δ_y (ξ): [loading] delta_y, or derived from w_over_gamma0."""
        if self.loading.delta_y is not None:
            return float(self.loading.delta_y)
        from dynfrac.model.parameters import delta_y_from_load

        return delta_y_from_load(self.model_params(), self.grid.height, self.loading.w_over_gamma0)

    def stability_limits(self):
        """Explicit Δt limits (dynfrac.model.StabilityLimits) for this grid spacing."""
        return self.model_params().stability_limits(self.grid.spacing)

    def to_toml(self) -> str:
        return config_to_toml(self)

    def hash(self) -> str:
        return config_hash(self)


# --------------------------------------------------------------------------- error conversion
def _fmt_value(v) -> str:
    if isinstance(v, bool):
        s = "true" if v else "false"
    elif isinstance(v, (int, float)):
        s = repr(v)
    elif isinstance(v, str):
        s = repr(v)
    elif isinstance(v, Mapping):
        s = "a table {" + ", ".join(str(k) for k in list(v)[:5]) + ("…" if len(v) > 5 else "") + "}"
    elif isinstance(v, (list, tuple)):
        s = f"an array of {len(v)}"
    elif v is None:
        s = "nothing (null)"
    else:
        s = f"{v!r} ({type(v).__name__})"
    s = _one_line(s)
    return s if len(s) <= 80 else s[:77] + "…"


def _num_bounds(info) -> tuple[str, str]:
    lo = hi = ""
    for m in info.metadata:
        if isinstance(m, annotated_types.Gt):
            lo = f"> {m.gt:g}"
        elif isinstance(m, annotated_types.Ge):
            lo = f"≥ {m.ge:g}"
        elif isinstance(m, annotated_types.Lt):
            hi = f"< {m.lt:g}"
        elif isinstance(m, annotated_types.Le):
            hi = f"≤ {m.le:g}"
    return lo, hi


def _base_type(annotation):
    """(base type, optional?) of a field annotation."""
    optional = False
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        optional = len(args) < len(typing.get_args(annotation))
        annotation = args[0]
    return annotation, optional


def _choices(section: str, key: str) -> list[str] | None:
    info = SECTIONS[section].model_fields[key]
    base, _ = _base_type(info.annotation)
    if typing.get_origin(base) is Literal:
        return list(typing.get_args(base))
    if section == "model" and key in ("energy", "degradation", "kinetic"):
        return _registry(key)
    return None


#: keys that take a number or the string "auto": their allowed values, as the reference writes them
_AUTO_KEYS = {("time", "dt"): 'a number > 0, or "auto"', ("time", "phi_substeps"): 'an integer in [1, 1000], or "auto"',
              ("output", "fields_every"): 'a number ≥ 0 (0 = never), or "auto"'}


def _allowed(section: str, key: str, with_type: bool = True) -> str:
    """'a number > 0 and ≤ 5', 'one of 'a', 'b'', 'true or false' (+ ' or omitted')."""
    if (section, key) in _AUTO_KEYS:
        return _AUTO_KEYS[(section, key)]
    info = SECTIONS[section].model_fields[key]
    base, optional = _base_type(info.annotation)
    choices = _choices(section, key)
    if choices is not None:
        s = "one of " + ", ".join(repr(c) for c in choices)
    elif base is bool:
        s = "true or false"
    elif base in (int, float):
        lo, hi = _num_bounds(info)
        rng = " and ".join(x for x in (lo, hi) if x)
        if with_type:
            s = ("an integer" if base is int else "a number") + (f" {rng}" if rng else "")
        else:
            s = rng or ("an integer" if base is int else "a finite number")
    else:
        s = "a string"
    if optional and with_type:
        s += " (or omitted)"
    return s


def _from_validation_error(e: ValidationError, prefix: tuple = ()) -> ConfigError:
    errors = []
    for err in e.errors():
        loc = tuple(prefix) + tuple(str(x) for x in err["loc"])
        errors.append(_describe(err, loc))
    if not errors:  # pragma: no cover - pydantic always reports something
        errors = [("config", _one_line(str(e)))]
    return ConfigError(errors[0][0], errors[0][1], errors)


def _describe(err: dict, loc: tuple) -> tuple[str, str]:
    etype = err["type"]
    value = err.get("input")
    sections = ", ".join(SECTIONS)
    if not loc:
        return "config", f"must be a table of sections ({sections}), got {_fmt_value(value)}"
    section = loc[0]
    if section not in SECTIONS:
        return section, f"unknown section; allowed sections: {sections}"
    if len(loc) == 1:
        if etype == "extra_forbidden":
            return section, f"unknown section; allowed sections: {sections}"
        return section, f"must be a table ([{section}]), got {_fmt_value(value)}"
    key = loc[1]
    dotted = f"{section}.{key}"
    fields = SECTIONS[section].model_fields
    if key not in fields:
        return dotted, f"unknown key; [{section}] allows: {', '.join(fields)}"
    if etype in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        return dotted, f"must be {_allowed(section, key, with_type=False)}, got {_fmt_value(value)}"
    if etype == "finite_number":
        return dotted, f"must be finite, {_allowed(section, key)}, got {_fmt_value(value)}"
    return dotted, f"must be {_allowed(section, key)}, got {_fmt_value(value)}"


# --------------------------------------------------------------------------- loading
def parse_override(text: str) -> tuple[str, str, Any]:
    """``"section.key=value"`` → (section, key, value); value in TOML syntax, else the bare string."""
    if not isinstance(text, str) or "=" not in text:
        raise ConfigError("override", f"expected section.key=value, got {_fmt_value(text)}")
    lhs, rhs = text.split("=", 1)
    lhs = lhs.strip()
    parts = lhs.split(".")
    if len(parts) != 2 or not all(parts):
        raise ConfigError(lhs or "override", f"override must name section.key, got {_fmt_value(text)}")
    section, key = parts
    if section not in SECTIONS:
        raise ConfigError(section, f"unknown section in override {text!r}; allowed sections: {', '.join(SECTIONS)}")
    fields = SECTIONS[section].model_fields
    if key not in fields:
        raise ConfigError(f"{section}.{key}", f"unknown key in override {text!r}; [{section}] allows: {', '.join(fields)}")
    raw = rhs.strip()
    try:
        doc = tomllib.loads(f"v = {raw}")
        value = doc["v"] if set(doc) == {"v"} else raw
    except tomllib.TOMLDecodeError:
        value = raw
    return section, key, value


def _apply_overrides(doc: dict, overrides) -> dict:
    doc = copy.deepcopy(doc)
    if isinstance(overrides, Mapping):
        items = []
        for dotted, value in overrides.items():
            section, key, _ = parse_override(f"{dotted}=0")
            items.append((section, key, value))
    else:
        if isinstance(overrides, str):
            overrides = [overrides]
        items = [parse_override(o) for o in overrides]
    for section, key, value in items:
        table = doc.get(section)
        if table is None:
            table = doc[section] = {}
        if not isinstance(table, dict):
            raise ConfigError(section, f"must be a table ([{section}]), got {_fmt_value(table)}")
        other = _EXCLUSIVE.get((section, key))
        if other is not None:
            table.pop(other, None)
        table[key] = value
    return doc


def config_from_dict(doc: Mapping, overrides: Iterable[str] | Mapping[str, Any] = ()) -> Config:
    """Validate a plain nested dict (plus overrides) into a Config; raises ConfigError only."""
    if not isinstance(doc, Mapping):
        raise ConfigError("config", f"must be a table of sections ({', '.join(SECTIONS)}), got {_fmt_value(doc)}")
    return Config.model_validate(_apply_overrides(dict(doc), overrides))


def config_from_toml(text: str, overrides: Iterable[str] | Mapping[str, Any] = (), source: str = "<string>") -> Config:
    """Parse TOML text (naming ``source`` in syntax errors) and validate it."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(source, f"TOML syntax error: {e}") from None
    return config_from_dict(doc, overrides)


def load_config(path: str | Path | None, overrides: Iterable[str] | Mapping[str, Any] = ()) -> Config:
    """Load and validate a configuration file (None → the defaults), then apply overrides.

    Raises ConfigError (one line) for an unreadable file, a TOML syntax error,
    an unknown section/key, a wrong type, a value out of range, an inconsistent
    combination (e.g. an unstable dt) and a bad override.
    """
    if path is None:
        return config_from_dict({}, overrides)
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise ConfigError(str(p), f"cannot read configuration file: {e.strerror or e}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(str(p), f"not UTF-8 text: {e.reason} at byte {e.start}") from None
    return config_from_toml(text, overrides, source=str(p))


def with_overrides(cfg: Config, overrides: Iterable[str] | Mapping[str, Any]) -> Config:
    """A new Config: ``cfg``'s original input document with overrides applied, re-validated.

    ``overrides`` is a list of ``"section.key=value"`` strings or a mapping
    ``{"section.key": python_value}``. Keys that were resolved from others
    (e.g. setup.crack_length from grid.width) are re-resolved unless the
    input gave them explicitly.
    """
    return config_from_dict(cfg._source if cfg._source is not None else config_to_dict(cfg), overrides)


# --------------------------------------------------------------------------- output, hash, diff
def config_to_dict(cfg: Config, drop_none: bool = False) -> dict:
    """The resolved configuration as a nested dict (None = omitted optional key)."""
    d = cfg.model_dump()
    if drop_none:
        d = {s: {k: v for k, v in t.items() if v is not None} for s, t in d.items()}
    return d


def _flat(cfg: Config) -> dict[str, Any]:
    return {f"{s}.{k}": v for s, t in config_to_dict(cfg).items() for k, v in t.items()}


def config_to_toml(cfg: Config) -> str:
    """The resolved configuration as commented TOML; ``load_config`` of it gives an equal Config."""
    lines = ["# dynfrac configuration (resolved: every key explicit; omitted keys are unset options)", ""]
    for section, table in config_to_dict(cfg).items():
        lines.append(f"[{section}]")
        fields = SECTIONS[section].model_fields
        for key, value in table.items():
            if value is None:
                lines.append(f"# {key} = (unset)")
                continue
            units = (fields[key].json_schema_extra or {}).get("units", "")
            rng = _allowed(section, key, with_type=True).replace(" (or omitted)", "")
            comment = f"  # {rng}" + (f" [{units}]" if units else "")
            lines.append(tomli_w.dumps({key: value}).rstrip("\n") + comment)
        lines.append("")
    return "\n".join(lines)


def _canonical(cfg: Config, exclude: Iterable[str]) -> str:
    flat = {k: v for k, v in _flat(cfg).items() if k not in set(exclude)}
    return json.dumps(flat, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def config_hash(cfg: Config) -> str:
    """sha256 (hex) of the canonical resolved configuration without :data:`HASH_EXCLUDED_KEYS`.

    Canonical form: JSON of the flat {dotted key: value} dict, sorted keys,
    floats in shortest round-trip repr. Equal hash ⇔ same physics, numerics
    and output schedule.
    """
    return hashlib.sha256(_canonical(cfg, HASH_EXCLUDED_KEYS).encode("ascii")).hexdigest()


def diff_configs(a: Config, b: Config, hashed_only: bool = False) -> list[str]:
    """Dotted keys whose resolved values differ (in section order); ``hashed_only`` skips HASH_EXCLUDED_KEYS."""
    fa, fb = _flat(a), _flat(b)
    keys = [k for k in fa if fa[k] != fb.get(k) or type(fa[k]) is not type(fb.get(k))]
    if hashed_only:
        keys = [k for k in keys if k not in HASH_EXCLUDED_KEYS]
    return keys


# --------------------------------------------------------------------------- reference
def _type_name(annotation) -> str:
    args = typing.get_args(annotation)
    if any(typing.get_origin(a) is Literal and typing.get_args(a) == ("auto",) for a in args):
        base = next(a for a in args if typing.get_origin(a) is not Literal)
        return {float: "float", int: "integer"}.get(base, str(base)) + ' or "auto"'
    base, optional = _base_type(annotation)
    if typing.get_origin(base) is Literal:
        name = "string"
    else:
        name = {float: "float", int: "integer", bool: "boolean", str: "string"}.get(base, str(base))
    return name + (" (optional)" if optional else "")


def describe_config() -> str:
    """A Markdown reference of every key (key, type, default, allowed, units, meaning)."""
    out = [
        "| key | type | default | allowed | units | meaning |",
        "|---|---|---|---|---|---|",
    ]
    for section, model in SECTIONS.items():
        for key, info in model.model_fields.items():
            extra = info.json_schema_extra or {}
            if "default_text" in extra:
                default = extra["default_text"]
            elif isinstance(info.default, bool):
                default = "true" if info.default else "false"
            elif isinstance(info.default, str):
                default = f'"{info.default}"'
            elif info.default is None:
                default = "unset"
            else:
                default = repr(info.default)
            allowed = _allowed(section, key, with_type=False) if _choices(section, key) is None else _allowed(section, key)
            if _base_type(info.annotation)[0] is bool:
                allowed = "true, false"
            cells = [f"`{section}.{key}`", _type_name(info.annotation), default, allowed, extra.get("units", ""),
                     info.description or ""]
            out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    excluded = ", ".join(f"`{k}`" for k in sorted(HASH_EXCLUDED_KEYS))
    out += [
        "",
        "All sections and keys are optional; unknown ones are errors. Numbers must be TOML numbers "
        "(not strings), integers must be integers. The configuration hash that guards checkpoint "
        f"resumption ignores {excluded}.",
    ]
    return "\n".join(out) + "\n"
