"""Atomic file writes: the final name only ever holds complete content.

Each write goes to a temporary file in the destination's directory
(``.<name>.<random>.tmp``), is flushed and fsync'ed, then ``os.replace``'d
over the final name, and the directory is fsync'ed so the rename itself is
durable. On any OSError (disk full, permission, …) the temporary file is
removed, the previous content (if any) is left untouched, and an
:class:`OutputError` with a one-line message is raised.
"""
from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = [
    "OutputError",
    "atomic_writer",
    "atomic_write_bytes",
    "atomic_write_text",
    "atomic_write_json",
    "fsync_dir",
    "json_default",
    "TMP_SUFFIX",
]

#: Fault-injection hook of the reliability tests (tests/faults): None (inert, the
#: normal case) or ``hook(point, path)``, called at the crash windows named by
#: :func:`fault_point`. Only ``dynfrac.simulation`` installs one, and only when
#: ``$DYNFRAC_FAULT`` is set.
fault_hook = None


def fault_point(point: str, path) -> None:
    """A crash window: ``"rename"`` (temporary file complete and fsync'ed, not yet renamed) or
    ``"fields-commit"`` (a snapshot's data written, not yet committed). No-op unless a hook is set."""
    if fault_hook is not None:
        fault_hook(point, Path(path))


TMP_SUFFIX = ".tmp"


def _umask() -> int:
    old = os.umask(0o022)
    os.umask(old)
    return old


_FILE_MODE = 0o666 & ~_umask()


class OutputError(OSError):
    """Writing an output file failed; ``str(err)`` is one line naming the file and the cause."""

    def __init__(self, message: str, errno_: int | None = None):
        super().__init__(" ".join(str(message).split()))
        if errno_ is not None:
            self.errno = errno_

    def __str__(self) -> str:  # OSError's own str would show "[Errno n] …" only when built with errno
        return self.args[0]

    def __reduce__(self):
        return (type(self), (self.args[0], self.errno))


def _describe_oserror(e: OSError) -> str:
    if e.errno is not None:
        name = errno.errorcode.get(e.errno, str(e.errno))
        return f"{e.strerror or os.strerror(e.errno)} ({name})"
    return str(e) or type(e).__name__


def fsync_dir(path: str | Path) -> None:
    """fsync a directory so a rename inside it is durable (no-op where unsupported)."""
    try:
        fd = os.open(str(path), os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_writer(path: str | Path, mode: str = "wb", encoding: str | None = None) -> Iterator[IO]:
    """Context manager yielding a file object whose content replaces ``path`` atomically on success.

    If the body raises, the temporary file is removed and ``path`` is left
    as it was; OSErrors are re-raised as OutputError, other exceptions as is.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_writer: mode must be 'wb' or 'w', got {mode!r}")
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    tmp: str | None = None
    try:
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TMP_SUFFIX, dir=directory)
        except OSError as e:
            raise OutputError(f"{path}: cannot create a temporary file in {directory}: {_describe_oserror(e)}", e.errno)
        try:
            with contextlib.suppress(OSError, AttributeError):
                os.fchmod(fd, _FILE_MODE)  # mkstemp makes 0600; give the usual umask-based mode
            f = os.fdopen(fd, mode, encoding=encoding if "b" not in mode else None)
        except BaseException:
            os.close(fd)
            raise
        with f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        fault_point("rename", path)
        os.replace(tmp, path)
        tmp = None
        fsync_dir(directory)
    except OutputError:
        raise
    except OSError as e:
        raise OutputError(f"{path}: write failed, previous content kept: {_describe_oserror(e)}", e.errno) from e
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def atomic_write_bytes(path: str | Path, data: bytes | bytearray | memoryview) -> None:
    """Replace ``path`` atomically with ``data``."""
    with atomic_writer(path, "wb") as f:
        f.write(data)


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> None:
    """Replace ``path`` atomically with ``text``."""
    atomic_write_bytes(path, text.encode(encoding))


def json_default(obj: Any):
    """``json.dumps(default=...)`` hook for NumPy scalars/arrays and paths."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")


def json_safe(obj):
    """A copy of ``obj`` with NumPy values as Python ones and NaN/±inf as None (recursively)."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [json_safe(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def atomic_write_json(path: str | Path, obj: Any, indent: int | None = 2) -> None:
    """Replace ``path`` atomically with ``obj`` as JSON (NumPy values converted)."""
    try:
        text = json.dumps(obj, indent=indent, default=json_default, ensure_ascii=False, sort_keys=False)
    except (TypeError, ValueError) as e:
        raise OutputError(f"{path}: cannot encode as JSON: {e}") from e
    atomic_write_text(path, text + "\n")
