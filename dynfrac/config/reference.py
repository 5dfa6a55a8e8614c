"""The Markdown configuration reference, :func:`describe_config` (``dynfrac config``, the README's key table).

One table row per key — key, type, default, allowed values, units, meaning — read from the field
definitions in :mod:`dynfrac.config.sections` (the allowed values as :mod:`dynfrac.config.messages`
writes them), then a note naming the keys the configuration hash ignores.
"""
from __future__ import annotations

import typing
from typing import Literal

from .canonical import HASH_EXCLUDED_KEYS
from .messages import _allowed, _base_type, _choices
from .sections import SECTIONS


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
