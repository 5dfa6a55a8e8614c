"""The run directory: where one run keeps everything it writes.

::

    <run>/
      config.toml        resolved configuration (dynfrac.io.config_to_toml)
      version.json       package / numpy / numba / python versions, command line, one entry per session
      timeseries.csv     dynfrac.io.TimeseriesWriter
      fields.zarr/       dynfrac.io.FieldWriter
      checkpoints/       ckpt_{step:012d}.npz (dynfrac.io.save_checkpoint)
      figures/
      summary.json       written atomically at the end (write_summary)

:meth:`RunDirectory.create` takes a validated :class:`~dynfrac.io.config.Config`,
so a directory is only ever made for a configuration that passed validation.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import sys
from pathlib import Path
from typing import Any

from .atomic import OutputError, atomic_write_json, atomic_write_text

__all__ = ["RunDirectory", "ConfigMismatch", "environment_info"]


class ConfigMismatch(Exception):
    """The run directory already holds a different configuration; ``keys`` lists the differing keys."""

    def __init__(self, path: Path, keys: list[str]):
        self.path = Path(path)
        self.keys = list(keys)
        super().__init__(
            f"{self.path}: run directory already holds a different configuration "
            f"(differs in: {', '.join(keys) or 'unknown keys'}); use force (--force) to replace it, "
            "or a new run directory"
        )

    def __reduce__(self):
        return (type(self), (self.path, self.keys))


def environment_info(command_line: list[str] | None = None) -> dict[str, Any]:
    """Versions of dynfrac and its numeric stack, platform and the command line."""
    import numpy

    try:
        from dynfrac import __version__ as version
    except ImportError:  # pragma: no cover
        version = "unknown"
    info: dict[str, Any] = {
        "dynfrac": version,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "platform": platform.platform(),
        "command_line": list(sys.argv if command_line is None else command_line),
        "started_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "pid": os.getpid(),
    }
    for mod in ("numba", "scipy", "zarr", "xarray", "pydantic"):
        try:
            info[mod] = __import__(mod).__version__
        except Exception:  # noqa: BLE001 - optional / broken installs just aren't recorded
            info[mod] = None
    return info


class RunDirectory:
    """Paths of a run directory; :meth:`create` makes it.

    ``RunDirectory(path)`` has no side effects (use it to read an existing
    run); ``RunDirectory.create(path, config)`` creates the layout.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)

    # ------------------------------------------------------------------ paths
    @property
    def config(self) -> Path:
        return self.path / "config.toml"

    @property
    def checkpoints(self) -> Path:
        return self.path / "checkpoints"

    @property
    def figures(self) -> Path:
        return self.path / "figures"

    @property
    def timeseries(self) -> Path:
        return self.path / "timeseries.csv"

    @property
    def fields(self) -> Path:
        return self.path / "fields.zarr"

    @property
    def summary(self) -> Path:
        return self.path / "summary.json"

    @property
    def version(self) -> Path:
        return self.path / "version.json"

    def exists(self) -> bool:
        return self.config.is_file()

    def __repr__(self) -> str:
        return f"RunDirectory({str(self.path)!r})"

    # ------------------------------------------------------------------ creation
    @classmethod
    def create(cls, path: str | Path, config, command_line: list[str] | None = None,
               force: bool = False) -> "RunDirectory":
        """Create (or reopen) the run directory for a validated ``config``.

        Writes config.toml (atomically) and appends this session to
        version.json. If config.toml already exists with a configuration whose
        :func:`config_hash` differs, raises :class:`ConfigMismatch` unless
        ``force``, which keeps the old file as ``config.replaced-<UTC time>.toml``.
        """
        from .config import Config, ConfigError, config_hash, config_to_toml, diff_configs, load_config

        if not isinstance(config, Config):
            raise TypeError(f"RunDirectory.create needs a validated dynfrac.io.Config, got {type(config).__name__}")
        rd = cls(path)
        if rd.path.exists() and not rd.path.is_dir():
            raise OutputError(f"{rd.path}: exists and is not a directory")
        if rd.config.is_file():
            try:
                old = load_config(rd.config)
                keys = diff_configs(old, config, hashed_only=True) if config_hash(old) != config_hash(config) else []
                differs = bool(keys) or config_hash(old) != config_hash(config)
            except ConfigError:
                keys, differs = ["config.toml (no longer valid)"], True
            if differs and not force:
                raise ConfigMismatch(rd.path, keys)
            if differs:
                stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
                try:
                    os.replace(rd.config, rd.path / f"config.replaced-{stamp}.toml")
                except OSError as e:
                    raise OutputError(f"{rd.config}: cannot set aside the old configuration: {e.strerror}") from e
        try:
            for d in (rd.path, rd.checkpoints, rd.figures):
                d.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OutputError(f"{rd.path}: cannot create run directory: {e.strerror or e}", e.errno) from e
        atomic_write_text(rd.config, config_to_toml(config))
        rd._record_session(command_line, config_hash(config))
        return rd

    def _record_session(self, command_line, chash: str) -> None:
        info = environment_info(command_line)
        info["config_hash"] = chash
        sessions = []
        if self.version.is_file():
            try:
                old = json.loads(self.version.read_text(encoding="utf-8"))
                sessions = list(old.get("sessions", [])) if isinstance(old, dict) else []
            except (OSError, ValueError):
                sessions = []
        sessions.append(info)
        atomic_write_json(self.version, {**info, "sessions": sessions})

    # ------------------------------------------------------------------ content
    def load_config(self):
        """The Config stored in config.toml."""
        from .config import load_config

        return load_config(self.config)

    def write_summary(self, summary: dict) -> None:
        """Replace summary.json atomically (NumPy values converted)."""
        atomic_write_json(self.summary, summary)

    def read_summary(self) -> dict | None:
        if not self.summary.is_file():
            return None
        return json.loads(self.summary.read_text(encoding="utf-8"))
