"""Checkpoints: one self-checking ``.npz`` file per checkpoint, written atomically.

File ``ckpt_{step:012d}.npz`` (uncompressed ``np.savez``) holds every State
array (``phi, ux, uy, vx, vy, ax, ay``) in its own dtype plus ``__meta__``, a
uint8 array of UTF-8 JSON with:

- ``format`` (1), ``step``, ``dissipated``, ``extra`` (``state.extra``; must be
  JSON-serialisable — NumPy arrays inside it (e.g. an MT19937
  ``bit_generator.state['state']['key']``) and NumPy scalars other than
  float64/int64/bool are stored bit-exactly and restored as NumPy values;
  float64/int64/bool scalars come back as the equal Python number; tuples come
  back as lists; Python ints of any size, e.g. a PCG64 state, are exact),
- ``checksum``: sha256 of the array payload (names, dtypes, shapes, bytes),
- ``config_hash`` and ``config_toml`` (the resolved configuration) when a
  ``config`` is given or the caller puts them in ``meta``,
- whatever else the caller passes in ``meta``.

Loading walks the checkpoints newest first and takes the first that opens and
whose checksum matches; unusable newer ones are reported (``report`` list and
a :class:`CheckpointWarning`) and renamed ``*.corrupt`` so they no longer take
a retention slot. Arrays come back bit-for-bit with their dtype.
"""
from __future__ import annotations

import base64
import contextlib
import datetime as _dt
import hashlib
import json
import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dynfrac.kernels.common import FIELDS, State

from .atomic import TMP_SUFFIX, OutputError, atomic_writer

__all__ = [
    "CheckpointError",
    "CheckpointMismatch",
    "CheckpointWarning",
    "LoadedCheckpoint",
    "checkpoint_path",
    "list_checkpoints",
    "array_checksum",
    "save_checkpoint",
    "read_checkpoint",
    "load_latest_checkpoint",
]

CHECKPOINT_FORMAT = 1
_NAME_RE = re.compile(r"^ckpt_(\d{12})\.npz$")
_META = "__meta__"


class CheckpointError(Exception):
    """A checkpoint file that cannot be used (unreadable, truncated, checksum mismatch)."""


class CheckpointWarning(UserWarning):
    """An unusable checkpoint was skipped."""


class CheckpointMismatch(Exception):
    """The newest good checkpoint was written with a different configuration.

    ``keys``: dotted configuration keys that differ (empty if unknown);
    ``path``: the checkpoint; ``stored_hash`` / ``expected_hash``.
    """

    def __init__(self, path: Path, keys: list[str], stored_hash: str | None, expected_hash: str, note: str = ""):
        self.path = Path(path)
        self.keys = list(keys)
        self.stored_hash = stored_hash
        self.expected_hash = expected_hash
        what = f"differs in: {', '.join(keys)}" if keys else (note or "differing keys unknown")
        super().__init__(
            f"{self.path}: checkpoint was written with a different configuration ({what}); "
            "refusing to resume — use force (--force) to resume anyway, or a new run directory"
        )
        self._note = note

    def __reduce__(self):
        return (type(self), (self.path, self.keys, self.stored_hash, self.expected_hash, self._note))


@dataclass
class LoadedCheckpoint:
    """Result of :func:`load_latest_checkpoint`; unpacks as ``state, meta = result``."""

    state: State
    meta: dict
    path: Path
    report: list[str] = field(default_factory=list)

    def __iter__(self):
        return iter((self.state, self.meta))


# --------------------------------------------------------------------------- JSON with exact numpy values
def _encode(obj: Any):
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        if a.dtype.hasobject:
            raise TypeError("object arrays are not serialisable")
        return {"__ndarray__": base64.b64encode(a.tobytes()).decode("ascii"), "dtype": a.dtype.str,
                "shape": list(a.shape)}
    if isinstance(obj, np.generic):
        if isinstance(obj, (np.floating, np.integer, np.bool_)) and not isinstance(obj, (np.float64, np.int64, np.bool_)):
            return {"__npscalar__": base64.b64encode(obj.tobytes()).decode("ascii"), "dtype": obj.dtype.str}
        return obj.item()
    raise TypeError(f"{type(obj).__name__} is not JSON-serialisable")


def _decode_hook(d: dict):
    if "__ndarray__" in d and set(d) == {"__ndarray__", "dtype", "shape"}:
        buf = base64.b64decode(d["__ndarray__"])
        return np.frombuffer(buf, dtype=np.dtype(d["dtype"])).reshape(d["shape"]).copy()
    if "__npscalar__" in d and set(d) == {"__npscalar__", "dtype"}:
        return np.frombuffer(base64.b64decode(d["__npscalar__"]), dtype=np.dtype(d["dtype"]))[0]
    return d


def _dumps(obj) -> str:
    return json.dumps(obj, default=_encode, ensure_ascii=False, allow_nan=True)


# --------------------------------------------------------------------------- helpers
def checkpoint_path(dirpath: str | Path, step: int) -> Path:
    return Path(dirpath) / f"ckpt_{int(step):012d}.npz"


def list_checkpoints(dirpath: str | Path) -> list[tuple[int, Path]]:
    """(step, path) of every ``ckpt_*.npz`` in ``dirpath``, oldest first."""
    d = Path(dirpath)
    if not d.is_dir():
        return []
    out = []
    for p in d.iterdir():
        m = _NAME_RE.match(p.name)
        if m and p.is_file():
            out.append((int(m.group(1)), p))
    return sorted(out)


def array_checksum(arrays: dict[str, np.ndarray]) -> str:
    """sha256 over (name, dtype, shape, C-order bytes) of each array in FIELDS order."""
    h = hashlib.sha256()
    for name in FIELDS:
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(memoryview(a).cast("B"))
    return h.hexdigest()


# --------------------------------------------------------------------------- save
def save_checkpoint(
    dirpath: str | Path,
    state: State,
    meta: dict | None = None,
    keep: int = 2,
    config=None,
) -> Path:
    """Write ``state`` (+ ``meta``) as ``dirpath/ckpt_{step:012d}.npz`` atomically; keep the newest ``keep``.

    ``config`` (a dynfrac.io.Config), if given, stores its hash and resolved
    TOML in the meta (``config_hash``, ``config_toml``). Older checkpoints are
    pruned only after the new one is durably in place. Raises OutputError on
    I/O failure (nothing is pruned then) and TypeError if ``state.extra`` or
    ``meta`` is not JSON-serialisable.
    """
    if int(keep) < 1:
        raise ValueError(f"keep must be ≥ 1, got {keep}")
    d = Path(dirpath)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"{d}: cannot create checkpoint directory: {e.strerror or e}", e.errno) from e
    arrays = state.arrays()
    shapes = {a.shape for a in arrays.values()}
    dtypes = {a.dtype for a in arrays.values()}
    if len(shapes) != 1 or len(dtypes) != 1:
        raise ValueError(f"state arrays must share one shape and dtype, got shapes {shapes}, dtypes {dtypes}")
    full = dict(meta or {})
    if config is not None:
        from ..config import config_hash, config_to_toml

        full.setdefault("config_hash", config_hash(config))
        full.setdefault("config_toml", config_to_toml(config))
    try:
        from dynfrac import __version__ as version
    except ImportError:  # pragma: no cover
        version = "unknown"
    full.update(
        format=CHECKPOINT_FORMAT,
        step=int(state.step),
        dissipated=float(state.dissipated),
        extra=state.extra,
        checksum=array_checksum(arrays),
        dtype=next(iter(dtypes)).str,
        shape=list(next(iter(shapes))),
        saved_at=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        dynfrac_version=version,
    )
    try:
        text = _dumps(full)
    except (TypeError, ValueError) as e:
        raise TypeError(f"checkpoint meta / state.extra is not JSON-serialisable: {e}") from None
    meta_arr = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    path = checkpoint_path(d, state.step)
    with atomic_writer(path, "wb") as f:
        np.savez(f, **{k: np.ascontiguousarray(v) for k, v in arrays.items()}, **{_META: meta_arr})
    _prune(d, keep)
    return path


def _prune(d: Path, keep: int) -> None:
    ckpts = list_checkpoints(d)
    for _, p in ckpts[:-keep] if len(ckpts) > keep else []:
        with contextlib.suppress(OSError):
            p.unlink()
    # leftovers of writes that were killed before their rename
    for p in d.glob(f".ckpt_*.npz.*{TMP_SUFFIX}"):
        with contextlib.suppress(OSError):
            p.unlink()


# --------------------------------------------------------------------------- load
def read_checkpoint(path: str | Path) -> tuple[State, dict]:
    """Read and verify one checkpoint; raises CheckpointError if it is unusable."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            names = set(z.files)
            missing = [k for k in (*FIELDS, _META) if k not in names]
            if missing:
                raise CheckpointError(f"missing entries {missing}")
            meta = json.loads(bytes(z[_META]).decode("utf-8"), object_hook=_decode_hook)
            arrays = {k: z[k] for k in FIELDS}
    except CheckpointError:
        raise
    except Exception as e:  # any failure to read means the file is unusable
        raise CheckpointError(f"unreadable ({type(e).__name__}: {' '.join(str(e).split())})") from e
    if not isinstance(meta, dict) or meta.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"unknown format {meta.get('format') if isinstance(meta, dict) else meta!r}")
    if array_checksum(arrays) != meta.get("checksum"):
        raise CheckpointError("checksum mismatch (corrupted array data)")
    m = _NAME_RE.match(path.name)
    if m and int(m.group(1)) != meta.get("step"):
        raise CheckpointError(f"file name says step {int(m.group(1))} but meta says {meta.get('step')}")
    extra = meta.get("extra") or {}
    state = State(
        **arrays, step=int(meta["step"]), dissipated=float(meta["dissipated"]), extra=extra if isinstance(extra, dict) else {}
    )
    return state, meta


def load_latest_checkpoint(
    dirpath: str | Path,
    expected_hash: str | None = None,
    force: bool = False,
    expected_config=None,
    quarantine: bool = True,
) -> LoadedCheckpoint | None:
    """The newest usable checkpoint in ``dirpath`` as ``LoadedCheckpoint`` (unpacks to ``state, meta``), or None.

    Unusable newer files are skipped, listed in ``result.report``, warned about
    (CheckpointWarning) and, with ``quarantine``, renamed ``<name>.corrupt``.
    If ``expected_hash`` (or the hash of ``expected_config``) differs from the
    checkpoint's ``config_hash``, raises CheckpointMismatch listing the
    differing keys (diffed against ``expected_config`` when given), unless
    ``force``, in which case the difference is only reported.
    """
    if expected_hash is None and expected_config is not None:
        from ..config import config_hash

        expected_hash = config_hash(expected_config)
    report: list[str] = []
    for step, path in reversed(list_checkpoints(dirpath)):
        try:
            state, meta = read_checkpoint(path)
        except CheckpointError as e:
            msg = f"{path.name}: skipped unusable checkpoint: {e}"
            if quarantine:
                bad = path.with_name(path.name + ".corrupt")
                try:
                    os.replace(path, bad)
                    msg += f"; renamed to {bad.name}"
                except OSError:
                    pass
            report.append(msg)
            warnings.warn(msg, CheckpointWarning, stacklevel=2)
            continue
        stored = meta.get("config_hash")
        if expected_hash is not None and stored != expected_hash:
            keys, note = _differing_keys(meta, expected_config)
            if not keys and note == _SAME_VALUES:
                # written by an older version: its configuration, read today (keys added since take their
                # defaults, which are the old behaviour), is the current one key for key
                report.append(f"{path.name}: configuration hash of an older dynfrac; every key equal — resuming")
                report.append(f"{path.name}: resumed from step {state.step}")
                return LoadedCheckpoint(state, meta, path, report)
            if not force:
                raise CheckpointMismatch(path, keys, stored, expected_hash, note)
            what = ", ".join(keys) if keys else (note or "unknown keys")
            report.append(f"{path.name}: configuration differs ({what}); resuming anyway (force)")
        report.append(f"{path.name}: resumed from step {state.step}")
        return LoadedCheckpoint(state, meta, path, report)
    return None


def _differing_keys(meta: dict, expected_config) -> tuple[list[str], str]:
    toml_text = meta.get("config_toml")
    if not toml_text:
        return [], "the checkpoint stores no configuration"
    if expected_config is None:
        return [], "no current configuration given to compare with"
    from ..config import ConfigError, config_from_toml, diff_configs

    try:
        stored = config_from_toml(toml_text, source="checkpoint config")
    except ConfigError as e:
        return [], f"the stored configuration no longer validates: {e}"
    keys = diff_configs(stored, expected_config, hashed_only=True)
    return keys, "" if keys else _SAME_VALUES


#: ``_differing_keys``' note when the stored configuration, read by this version, equals the current one
_SAME_VALUES = "hash differs but no key does (hash scheme changed?)"
