"""The eight configuration sections: every key with its type, default, bounds, units and description.

One pydantic model per TOML table — ``[model]``, ``[grid]``, ``[loading]``, ``[time]``, ``[setup]``,
``[damping]``, ``[run]``, ``[output]`` — collected in :data:`SECTIONS` (in document order, which is
also the order of ``config.toml`` and of the reference). Each field's bounds are pydantic
constraints (``gt``, ``le``, …), which :mod:`dynfrac.config.messages` turns into the allowed ranges
quoted in error messages, ``config.toml`` comments and the reference. The ``[model]`` keys' defaults,
bounds, units and descriptions are not written here: :class:`ModelSection` builds its fields from the
physics' own table, :data:`dynfrac.model.parameters.MODEL_PARAMETERS`. Per-section resolution
(``model.e_c`` defaulting to 0.1, ``loading.w_over_gamma0`` to 2.0) is done here; the resolution and
checks that involve several sections are in :class:`dynfrac.config.schema.Config`.
"""
from __future__ import annotations

from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from pydantic_core import PydanticCustomError

from dynfrac.kernels import BACKENDS
from dynfrac.model.parameters import DEFAULT_E_C, MODEL_PARAMETERS
from dynfrac.setups import SETUP_KINDS

from .errors import ConfigError


# --------------------------------------------------------------------------- registries
def _registry(name: str) -> list[str]:
    """The allowed names of model key ``name`` ('energy', 'degradation', 'kinetic', 'mass'): its registry's keys."""
    return sorted(MODEL_PARAMETERS[name].choices)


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


def _model_field(name: str):
    """The Field of model key ``name``, from its entry in :data:`dynfrac.model.parameters.MODEL_PARAMETERS`."""
    spec = MODEL_PARAMETERS[name]
    return _f(spec.default, spec.doc, units=spec.unit, default_text=spec.default_text, **spec.constraints())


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
    """[model] — the physics (dynfrac.model): defaults, bounds, units and meanings from
    :data:`dynfrac.model.parameters.MODEL_PARAMETERS` (the fields below only give each key its type)."""

    section: ClassVar[str] = "model"

    energy: str = _model_field("energy")
    degradation: str = _model_field("degradation")
    kinetic: str = _model_field("kinetic")
    mass: str = _model_field("mass")
    g_delta: float = _model_field("g_delta")
    e_c: float | None = _model_field("e_c")
    gamma0: float | None = _model_field("gamma0")
    beta: float = _model_field("beta")
    j_min: float = _model_field("j_min")

    @field_validator(*(s.name for s in MODEL_PARAMETERS.values() if s.choices is not None))
    @classmethod
    def _known_choice(cls, v: str, info):
        return _check_choice(v, info.field_name)

    @model_validator(mode="after")
    def _resolve(self):
        if self.e_c is None and self.gamma0 is None:
            self._set("e_c", DEFAULT_E_C)
        return self


if tuple(ModelSection.model_fields) != tuple(MODEL_PARAMETERS):  # one key in the table, one field here
    raise TypeError(f"ModelSection's keys {tuple(ModelSection.model_fields)} are not those of "
                    f"dynfrac.model.parameters.MODEL_PARAMETERS {tuple(MODEL_PARAMETERS)}")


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

    kind: Literal[SETUP_KINDS] = _f(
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

    backend: Literal[BACKENDS] = _f(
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

#: Mutually exclusive pairs, (section, key) → the other key of that section: a document gives at most
#: one of each pair, and overriding one removes the other from the base document
#: (:func:`dynfrac.config.overrides.apply_overrides`).
EXCLUSIVE_KEYS: dict[tuple[str, str], str] = {
    **{("model", s.name): s.exclusive_with for s in MODEL_PARAMETERS.values() if s.exclusive_with},
    ("loading", "w_over_gamma0"): "delta_y",
    ("loading", "delta_y"): "w_over_gamma0",
}

