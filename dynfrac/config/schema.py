"""The run configuration, :class:`Config`: the eight sections, cross-section checks and resolution.

A validated :class:`Config` is fully explicit. Keys whose default depends on other keys are filled in at
validation time: ``model.e_c`` (0.1 unless ``model.gamma0`` is given), ``loading.w_over_gamma0`` (2.0
unless ``loading.delta_y`` is given) — both in :mod:`dynfrac.config.sections` — and, here,
``setup.crack_length`` (strip: width/2; centred: 0.1·width), ``setup.treadmill`` (strip: true;
centred: false), ``time.dt`` and ``time.phi_substeps`` (where "auto"). The checks that involve several
keys (grid multiples, crack and damping bands inside the box, the model's derived quantities, the load,
the time step against the stability limits) raise :class:`~dynfrac.config.errors.ConfigError`.
``output.fields_every = "auto"`` stays "auto" (and is hashed as such); :meth:`Config.fields_interval`
computes it.
"""
from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, model_validator

from ..setups import SETUP_KINDS, setup_class
from .canonical import _canonical, config_hash, config_to_toml
from .errors import ConfigError, _key_text
from .messages import _from_validation_error
from .sections import (
    SECTIONS,
    DampingSection,
    GridSection,
    LoadingSection,
    ModelSection,
    OutputSection,
    RunSection,
    SetupSection,
    TimeSection,
)

_MAX_NODES_PER_SIDE = 1_000_000

#: output.fields_every = "auto": about this many snapshots over the expected run …
AUTO_SNAPSHOTS = 20
#: … whose length is estimated from run.max_distance at this crack speed (c_s)
EXPECTED_SPEED = 0.8


class Config(BaseModel):
    """A validated, fully resolved run configuration (see the :mod:`dynfrac.config` docstring).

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
        rules = setup_class(s.kind)  # the setup's own rules (class attributes of dynfrac.setups)
        if s.crack_length is None:
            s._set("crack_length", rules.default_crack_fraction * W)
        elif not s.crack_length < rules.max_crack_fraction * W:
            frac = rules.max_crack_fraction
            limit = "grid.width" if frac == 1.0 else f"grid.width/{1.0 / frac:g}"
            raise ConfigError(
                "setup.crack_length",
                f"must be > 0 and < {limit} ({frac * W!r}) for {rules.seed_description}, got {s.crack_length!r}",
            )
        if s.treadmill is None:
            s._set("treadmill", rules.has_treadmill)
        elif s.treadmill and not rules.has_treadmill:
            with_treadmill = " / ".join(k for k in SETUP_KINDS if setup_class(k).has_treadmill)
            raise ConfigError(
                "setup.treadmill",
                f"only the {with_treadmill} setup has a treadmill: must be false or omitted for kind = {s.kind!r}",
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
            params = self.model_params()
            out["auto_fraction"] = auto_fraction(params.energy, params.mass, params.mass_floor, params.degradation)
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
            free = setup_class(s.kind).free_run_length(g.width, s.crack_length)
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
        """The :class:`dynfrac.model.ModelParameters` of [model] (``ModelParameters.from_config``)."""
        from dynfrac.model.parameters import ModelParameters

        return ModelParameters.from_config(self.model)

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
