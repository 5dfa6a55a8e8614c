"""The canonical forms of a configuration: nested dict, commented TOML (``config.toml``), hash and diff.

:func:`config_to_toml` writes the resolved configuration (every key explicit) with each key's allowed
range and units as a comment; loading it back gives an equal Config and the same :func:`config_hash`.
The hash is the sha256 of the flat ``{dotted key: value}`` JSON without :data:`HASH_EXCLUDED_KEYS`;
resumed runs and checkpoints compare it, so this module's output must never change for a given
configuration.

The functions take a validated :class:`dynfrac.config.schema.Config` but only call its
``model_dump()``; they do not import it (the annotations are never evaluated), because Config's own
``hash()``, ``to_toml()`` and ``__hash__`` use this module.
"""
from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from typing import Any

import tomli_w

from .messages import _allowed
from .sections import SECTIONS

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

