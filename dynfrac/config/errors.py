"""The configuration error, :class:`ConfigError`, and how values are written in its messages.

Loading a configuration raises nothing but :class:`ConfigError`; ``str(err)`` is one line naming the
dotted key, what is wrong and what is allowed (e.g. ``grid.spacing: must be > 0 and ≤ 5, got -1``).
The translation of pydantic's validation errors into such lines is in :mod:`dynfrac.config.messages`.
"""
from __future__ import annotations

from collections.abc import Mapping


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


def _fmt_value(v) -> str:
    """A value as the messages quote it ("got …"): short, on one line, TOML-ish."""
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
