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

:meth:`RunDirectory.create` takes a validated :class:`~dynfrac.config.Config`,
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

from .atomic import OutputError, atomic_write_json, atomic_write_text, json_safe

__all__ = ["RunDirectory", "ConfigMismatch", "RunDirRefused", "RunDirPlan", "classify_run_dir", "plan_run_dir",
           "environment_info"]


class ConfigMismatch(Exception):
    """The run directory already holds a different configuration; ``keys`` lists the differing keys.

    ``hint``: what to do about it (the end of the one-line message).
    """

    DEFAULT_HINT = "use force (--force) to replace it, or a new run directory"

    def __init__(self, path: Path, keys: list[str], hint: str | None = None):
        self.path = Path(path)
        self.keys = list(keys)
        self.hint = hint
        super().__init__(
            f"{self.path}: run directory already holds a different configuration "
            f"(differs in: {', '.join(keys) or 'unknown keys'}); {hint or self.DEFAULT_HINT}"
        )

    def __reduce__(self):
        return (type(self), (self.path, self.keys, self.hint))


class RunDirRefused(Exception):
    """A command will not run in this directory; nothing in it was written (one-line message)."""

    def __init__(self, path: Path, reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")

    def __reduce__(self):
        return (type(self), (self.path, self.reason))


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
        from ..config import Config, ConfigError, config_hash, config_to_toml, diff_configs, load_config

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
    def checkpoint_steps(self) -> list[int]:
        """Steps of the checkpoint files present (by name; nothing is read)."""
        from .checkpoint import list_checkpoints

        return [step for step, _ in list_checkpoints(self.checkpoints)] if self.checkpoints.is_dir() else []

    def load_config(self):
        """The Config stored in config.toml."""
        from ..config import load_config

        return load_config(self.config)

    def write_summary(self, summary: dict) -> None:
        """Replace summary.json atomically (NumPy values converted; NaN/±inf written as null, so the file is
        strict JSON — e.g. ``v`` of a run shorter than the speed window)."""
        atomic_write_json(self.summary, json_safe(summary))

    def read_summary(self) -> dict | None:
        if not self.summary.is_file():
            return None
        return json.loads(self.summary.read_text(encoding="utf-8"))


# ---------------------------------------------------------------------- the run-directory contract
#: what RunDirectory.create leaves in a directory when killed before config.toml is written
_START_LEFTOVERS = ("checkpoints", "figures")


def classify_run_dir(path: str | Path) -> str:
    """What ``path`` holds, without writing anything.

    ``"absent"`` (nothing there), ``"not-a-directory"``, ``"empty"`` (an empty directory, or one that holds
    only what a start killed before writing config.toml leaves: empty ``checkpoints/``, ``figures/`` and
    temporary files), ``"run"`` (a dynfrac run directory: it holds ``config.toml``) or ``"other"`` (a
    non-empty directory that is not a dynfrac run).
    """
    from .atomic import TMP_SUFFIX

    p = Path(path)
    if not p.exists() and not p.is_symlink():
        return "absent"
    if not p.is_dir():
        return "not-a-directory"
    if (p / "config.toml").is_file():
        return "run"
    for e in p.iterdir():
        if e.name in _START_LEFTOVERS and e.is_dir() and not e.is_symlink() and not any(e.iterdir()):
            continue
        if e.name.startswith(".") and e.name.endswith(TMP_SUFFIX) and e.is_file():
            continue
        return "other"
    return "empty"


def _listing(p: Path, n: int = 3) -> str:
    names = sorted(e.name + ("/" if e.is_dir() else "") for e in p.iterdir())
    return ", ".join(names[:n]) + (f" and {len(names) - n} more" if len(names) > n else "")


def _run_state(rd: RunDirectory) -> str:
    """A few words on how far the run in ``rd`` got (summary.json, checkpoint names)."""
    try:
        summ = rd.read_summary()
    except (OSError, ValueError):
        summ = None
    steps = rd.checkpoint_steps()
    if isinstance(summ, dict) and summ.get("status"):
        st = summ["status"]
        return f"{st if st in ('finished', 'interrupted') else f'stopped ({st})'} at step {summ.get('step')}"
    if steps:
        return f"checkpointed at step {steps[-1]}"
    return "not checkpointed yet"


def _stored_checkpoint_hash(rd: RunDirectory):
    """(checkpoint path, its config_hash) of the newest checkpoint whose metadata can be read, else None.

    Reads the metadata entry only (the arrays and their checksum are verified when the run loads it)."""
    from .checkpoint import _META, list_checkpoints

    import numpy as np

    for _, path in reversed(list_checkpoints(rd.checkpoints) if rd.checkpoints.is_dir() else []):
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(bytes(z[_META]).decode("utf-8"))
        except Exception:  # noqa: BLE001 - damaged: the run skips it; look at the previous one
            continue
        if isinstance(meta, dict):
            return path, meta
    return None


class RunDirPlan:
    """What ``dynfrac run`` will do with its run directory, decided by :func:`plan_run_dir`.

    ``action``: ``"new"`` (start a run in an absent or empty directory), ``"resume"`` (continue the run in
    it) or ``"restart"`` (``--force``: move the old run aside, then start a new one). ``keys``: the
    configuration keys in which the old run differs (restart, forced resume). Nothing is written until
    :meth:`apply`, which only ever renames (a restart) and returns where the old run went.
    """

    def __init__(self, path: Path, action: str, keys: list[str] | None = None, state: str = ""):
        self.path = Path(path)
        self.action = action
        self.keys = list(keys or [])
        self.state = state
        self.moved_to: Path | None = None

    def __repr__(self) -> str:
        return f"RunDirPlan({str(self.path)!r}, {self.action!r}, keys={self.keys})"

    def aside_path(self, now: _dt.datetime | None = None) -> Path:
        """``<dir>.old-<UTC time>`` beside the run (``-2``, ``-3``, … appended if that exists)."""
        stamp = (now or _dt.datetime.now(_dt.timezone.utc)).strftime("%Y%m%dT%H%M%SZ")
        base = self.path.parent / f"{self.path.name}.old-{stamp}"
        cand, k = base, 1
        while cand.exists() or cand.is_symlink():
            k += 1
            cand = base.with_name(f"{base.name}-{k}")
        return cand

    def apply(self, log=None) -> Path | None:
        """Carry out the plan's only write: a restart renames the old run aside (never deletes it)."""
        if self.action != "restart" or self.moved_to is not None:
            return self.moved_to
        dest = self.aside_path()
        try:
            os.rename(self.path, dest)
        except OSError as e:
            raise OutputError(f"{self.path}: cannot move the old run aside to {dest}: {e.strerror or e}",
                              e.errno) from e
        self.moved_to = dest
        if log is not None:
            what = f"differs in: {', '.join(self.keys)}" if self.keys else "same configuration"
            log(f"dynfrac: --force: moved the earlier run ({self.state}; {what}) aside to {dest}")
        return dest


def plan_run_dir(path: str | Path, config, *, resume: bool = False, force: bool = False) -> RunDirPlan:
    """Check ``path`` against the run-directory contract of ``dynfrac run``; write nothing.

    * absent or empty directory: a new run (``--resume``: refused, there is nothing to resume);
    * a file, or a non-empty directory that is not a dynfrac run: always refused;
    * a run directory without ``resume``: refused — the same configuration (equal :func:`config_hash`) with
      "use --resume to continue, --force to start over", a different one naming the differing keys —
      unless ``force``: then the old run is moved aside (:meth:`RunDirPlan.apply`) and a new one starts;
    * a run directory with ``resume``: its config.toml and its newest checkpoint must hold ``config``'s
      configuration, unless ``force`` (resume anyway, as before).

    Raises :class:`RunDirRefused`, :class:`ConfigMismatch` or
    :class:`~dynfrac.io.checkpoint.CheckpointMismatch` (each a one-line message).
    """
    from .checkpoint import _SAME_VALUES, CheckpointMismatch, _differing_keys
    from ..config import ConfigError, config_hash, diff_configs, load_config

    p = Path(path)
    kind = classify_run_dir(p)
    if kind == "not-a-directory":
        raise RunDirRefused(p, "exists and is not a directory")
    if kind == "other":
        raise RunDirRefused(p, f"not empty and not a dynfrac run directory (no config.toml; holds {_listing(p)}); "
                               "refusing to write into it — choose a new or empty directory")
    if kind in ("absent", "empty"):
        if resume:
            raise RunDirRefused(p, "no dynfrac run to resume here (no config.toml); start one with "
                                   "dynfrac run [CONFIG] --out DIR")
        return RunDirPlan(p, "new")
    rd = RunDirectory(p)
    state = _run_state(rd)
    chash = config_hash(config)
    old = None
    try:
        old = load_config(rd.config)
        keys = diff_configs(old, config, hashed_only=True) if config_hash(old) != chash else []
        same = config_hash(old) == chash
    except ConfigError:
        keys, same = ["config.toml (no longer valid)"], False
    if not resume:
        if p.resolve() == Path.cwd().resolve() or Path.cwd().resolve().is_relative_to(p.resolve()):
            if force:
                raise RunDirRefused(p, "holds a run and is (or contains) the current directory; --force cannot "
                                       "move it aside from here — run the command from another directory")
        if not force:
            if same:
                raise RunDirRefused(p, f"already holds a run of this configuration ({state}); "
                                       "use --resume to continue, --force to start over")
            raise ConfigMismatch(p, keys, hint=f"the run there is {state}; use --force to move it aside and start "
                                               "over, or choose a new --out directory")
        return RunDirPlan(p, "restart", keys, state)
    if not same and old is not None and float(old.time.dt) != float(config.time.dt):
        # not even with --force: the run's clock is t = step · Δt (kernels.Clock), so every later row, snapshot
        # and speed would be at the wrong time
        raise RunDirRefused(p, f"time.dt: the run was made with Δt = {float(old.time.dt):.6g}, not "
                               f"{float(config.time.dt):.6g}; a run cannot change its time step on resume "
                               "(t = step · Δt), not even with --force — start a new run (a new --out directory)")
    if not same and not force:
        raise ConfigMismatch(p, keys, hint="use --resume --force to continue with the new configuration, "
                                           "or a new --out directory")
    if not force:
        got = _stored_checkpoint_hash(rd)
        if got is not None and got[1].get("config_hash") != chash:
            ck, meta = got
            ckeys, note = _differing_keys(meta, config)
            if ckeys or note != _SAME_VALUES:  # (an older version's hash of the same configuration resumes)
                raise CheckpointMismatch(ck, ckeys, meta.get("config_hash"), chash, note)
    return RunDirPlan(p, "resume", keys, state)
