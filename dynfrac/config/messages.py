"""How a key's allowed values are written, and pydantic validation errors turned into :class:`ConfigError`.

:func:`_allowed` renders a key's type and bounds as text (``a number > 0 and ≤ 5``, ``one of 'cpu', …``,
``true or false``) from the field definitions in :mod:`dynfrac.config.sections`; the one-line error
messages, the comments of ``config.toml`` (:mod:`dynfrac.config.canonical`) and the Markdown reference
(:mod:`dynfrac.config.reference`) all quote it, so they always agree with the schema.
:func:`_from_validation_error` converts a pydantic ``ValidationError`` into a :class:`ConfigError`
whose message names the first bad key and counts the others.
"""
from __future__ import annotations

import types
import typing
from typing import Literal

import annotated_types
from pydantic import ValidationError

from .errors import ConfigError, _fmt_value, _one_line
from .sections import SECTIONS, _registry


# --------------------------------------------------------------------------- allowed values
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
    if section == "model" and key in ("energy", "degradation", "kinetic", "mass"):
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


# --------------------------------------------------------------------------- error conversion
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
