"""Atomic writes: complete content or the old content, never a half-written file."""
from __future__ import annotations

import errno
import json
import os

import numpy as np
import pytest

from dynfrac.io import OutputError, atomic_write_bytes, atomic_write_json, atomic_write_text, atomic_writer


def _no_temp_files(d):
    return [p.name for p in d.iterdir() if p.name.endswith(".tmp")] == []


def test_write_and_replace(tmp_path):
    p = tmp_path / "a.txt"
    atomic_write_text(p, "one")
    assert p.read_text() == "one"
    atomic_write_bytes(p, b"two")
    assert p.read_bytes() == b"two"
    assert _no_temp_files(tmp_path)
    umask = os.umask(0o022)
    os.umask(umask)
    assert p.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.mark.parametrize("target", ["os.replace", "os.fsync"])
def test_failure_keeps_old_content_and_removes_temp(tmp_path, monkeypatch, target):
    p = tmp_path / "state.json"
    atomic_write_text(p, "old content")
    monkeypatch.setattr(target, _enospc)
    with pytest.raises(OutputError) as ei:
        atomic_write_text(p, "new content that must not appear")
    monkeypatch.undo()
    assert p.read_text() == "old content"
    assert _no_temp_files(tmp_path)
    msg = str(ei.value)
    assert str(p) in msg and "ENOSPC" in msg and "\n" not in msg
    assert ei.value.errno == errno.ENOSPC
    assert isinstance(ei.value, OSError)


def test_failure_while_writing_the_body(tmp_path):
    p = tmp_path / "big.bin"
    atomic_write_bytes(p, b"A" * 100)

    with pytest.raises(OutputError):
        with atomic_writer(p) as f:
            f.write(b"B" * 50)  # half of the new content is in the temp file …
            raise OSError(errno.ENOSPC, "No space left on device")  # … when the disk fills
    assert p.read_bytes() == b"A" * 100
    assert _no_temp_files(tmp_path)


def test_non_os_error_in_body_propagates_unchanged(tmp_path):
    p = tmp_path / "x"
    with pytest.raises(ZeroDivisionError):
        with atomic_writer(p) as f:
            f.write(b"x")
            1 / 0
    assert not p.exists() and _no_temp_files(tmp_path)


def test_missing_directory_is_an_output_error(tmp_path):
    with pytest.raises(OutputError) as ei:
        atomic_write_text(tmp_path / "no" / "such" / "dir.txt", "x")
    assert "\n" not in str(ei.value)


def test_json_with_numpy_values(tmp_path):
    p = tmp_path / "s.json"
    atomic_write_json(p, {"a": np.float32(1.5), "b": np.arange(3), "c": np.int64(7), "d": 0.1})
    assert json.loads(p.read_text()) == {"a": 1.5, "b": [0, 1, 2], "c": 7, "d": 0.1}
    with pytest.raises(OutputError):
        atomic_write_json(p, {"bad": object()})
    assert json.loads(p.read_text())["c"] == 7
