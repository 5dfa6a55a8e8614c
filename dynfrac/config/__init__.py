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

Modules (each imports only the ones above it):

- :mod:`~dynfrac.config.errors` — :class:`ConfigError` and how values are quoted in its messages;
- :mod:`~dynfrac.config.sections` — the eight sections: keys, types, defaults, bounds, units, meanings
  (:data:`SECTIONS`, :data:`EXCLUSIVE_KEYS`);
- :mod:`~dynfrac.config.messages` — a key's allowed values as text; pydantic errors → ConfigError;
- :mod:`~dynfrac.config.canonical` — dict and ``config.toml`` forms, :func:`config_hash`
  (:data:`HASH_EXCLUDED_KEYS`), :func:`diff_configs`;
- :mod:`~dynfrac.config.schema` — :class:`Config`: cross-section checks, resolution, derived quantities;
- :mod:`~dynfrac.config.overrides` — :func:`parse_override`, :func:`apply_overrides`;
- :mod:`~dynfrac.config.load` — TOML file / text / dict / Config + overrides → Config;
- :mod:`~dynfrac.config.reference` — the Markdown reference, :func:`describe_config`.

This package does not import :mod:`dynfrac.io` (which re-exports its public names).
"""
from .canonical import HASH_EXCLUDED_KEYS, config_hash, config_to_dict, config_to_toml, diff_configs
from .errors import ConfigError
from .load import (
    config_from_dict,
    config_from_toml,
    load_config,
    parse_toml_document,
    read_toml_document,
    with_overrides,
)
from .overrides import apply_overrides, parse_override
from .reference import describe_config
from .schema import Config
from .sections import (
    EXCLUSIVE_KEYS,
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
    "EXCLUSIVE_KEYS",
    "HASH_EXCLUDED_KEYS",
    "load_config",
    "config_from_dict",
    "config_from_toml",
    "read_toml_document",
    "parse_toml_document",
    "with_overrides",
    "parse_override",
    "apply_overrides",
    "config_to_dict",
    "config_to_toml",
    "config_hash",
    "diff_configs",
    "describe_config",
]
