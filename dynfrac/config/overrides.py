"""Overrides: the ``--set section.key=value`` syntax, and applying overrides to a configuration document.

Values are parsed with TOML value syntax (``1e-3``, ``true``, ``"text"``), falling back to the bare text
as a string (so ``--set run.backend=cuda`` works). Overriding one of the mutually exclusive pairs
(:data:`~dynfrac.config.sections.EXCLUSIVE_KEYS`: ``model.e_c``/``model.gamma0``,
``loading.w_over_gamma0``/``loading.delta_y``) removes the other one from the base document. Both
functions work on plain (unvalidated) documents; :func:`dynfrac.config.load.config_from_dict` and
:func:`~dynfrac.config.load.with_overrides` validate the result.
"""
from __future__ import annotations

import copy
import tomllib
from collections.abc import Iterable, Mapping
from typing import Any

from .errors import ConfigError, _fmt_value
from .sections import EXCLUSIVE_KEYS, SECTIONS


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


def apply_overrides(doc: dict, overrides: Iterable[str] | Mapping[str, Any]) -> dict:
    """A deep copy of the document ``doc`` with ``overrides`` applied (not validated).

    ``overrides`` is a ``"section.key=value"`` string, a list of them, or a mapping
    ``{"section.key": python_value}``; an unknown section or key, or a section of ``doc`` that is not
    a table, raises :class:`ConfigError`.
    """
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
        other = EXCLUSIVE_KEYS.get((section, key))
        if other is not None:
            table.pop(other, None)
        table[key] = value
    return doc
