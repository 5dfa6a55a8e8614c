"""Reading a configuration: a TOML file, TOML text, a plain dict or an existing Config (+ overrides) → Config.

Every function validates and raises nothing but :class:`~dynfrac.config.errors.ConfigError` (one line):
an unreadable file, text that is not UTF-8, a TOML syntax error, an unknown section or key, a wrong
type, a value out of range, an inconsistent combination (e.g. an unstable dt) and a bad override.
:func:`read_toml_document` and :func:`parse_toml_document` are the reading and parsing steps alone
(a plain, unvalidated document), for callers that merge documents before validating them.
"""
from __future__ import annotations

import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .canonical import config_to_dict
from .errors import ConfigError, _fmt_value
from .overrides import apply_overrides
from .schema import Config
from .sections import SECTIONS


def config_from_dict(doc: Mapping, overrides: Iterable[str] | Mapping[str, Any] = ()) -> Config:
    """Validate a plain nested dict (plus overrides) into a Config; raises ConfigError only."""
    if not isinstance(doc, Mapping):
        raise ConfigError("config", f"must be a table of sections ({', '.join(SECTIONS)}), got {_fmt_value(doc)}")
    return Config.model_validate(apply_overrides(dict(doc), overrides))


def parse_toml_document(text: str, source: str = "<string>") -> dict:
    """The plain (unvalidated) document of TOML text; a syntax error raises ConfigError naming ``source``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(source, f"TOML syntax error: {e}") from None


def read_toml_document(path: str | Path) -> dict:
    """The plain (unvalidated) document of a TOML file; raises ConfigError (naming the file) when it
    cannot be read, is not UTF-8 text or is not valid TOML."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise ConfigError(str(p), f"cannot read configuration file: {e.strerror or e}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(str(p), f"not UTF-8 text: {e.reason} at byte {e.start}") from None
    return parse_toml_document(text, source=str(p))


def config_from_toml(text: str, overrides: Iterable[str] | Mapping[str, Any] = (), source: str = "<string>") -> Config:
    """Parse TOML text (naming ``source`` in syntax errors) and validate it."""
    return config_from_dict(parse_toml_document(text, source), overrides)


def load_config(path: str | Path | None, overrides: Iterable[str] | Mapping[str, Any] = ()) -> Config:
    """Load and validate a configuration file (None → the defaults), then apply overrides.

    Raises ConfigError (one line) for an unreadable file, a TOML syntax error,
    an unknown section/key, a wrong type, a value out of range, an inconsistent
    combination (e.g. an unstable dt) and a bad override.
    """
    if path is None:
        return config_from_dict({}, overrides)
    return config_from_dict(read_toml_document(path), overrides)


def with_overrides(cfg: Config, overrides: Iterable[str] | Mapping[str, Any]) -> Config:
    """A new Config: ``cfg``'s original input document with overrides applied, re-validated.

    ``overrides`` is a list of ``"section.key=value"`` strings or a mapping
    ``{"section.key": python_value}``. Keys that were resolved from others
    (e.g. setup.crack_length from grid.width) are re-resolved unless the
    input gave them explicitly.
    """
    return config_from_dict(cfg._source if cfg._source is not None else config_to_dict(cfg), overrides)
