"""Shared helpers of the fault tests: run the CLI, compare run directories, count the figures.

The figures (kills survived, corrupted checkpoints detected, bad inputs tried,
results compared / lost) are counted in ``FIGURES`` by the tests, only after
their assertions passed (``lost`` is counted when a comparison fails), and
printed at the end of the session by ``conftest.pytest_terminal_summary``.
"""
from __future__ import annotations

import collections
import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np

from dynfrac.io import list_checkpoints, open_fields, read_checkpoint

HERE = Path(__file__).parent
STRIP = HERE / "strip.toml"
FIGURES: collections.Counter = collections.Counter()
_LOCK = threading.Lock()
PHYSICS_KEYS = ("status", "step", "t", "x_tip", "y_tip", "v", "v_max", "d_over_H", "x_offset", "dissipated",
                "setup", "model", "relaxation", "config_hash")
FINAL_STEP = 2000  # run.max_steps of strip.toml


def count(key: str, n: int = 1) -> None:
    """Add n to a figure (thread-safe: some tests run scenarios side by side)."""
    with _LOCK:
        FIGURES[key] += n


def env(fault: str | None = None, **extra) -> dict:
    e = {k: v for k, v in os.environ.items() if k != "DYNFRAC_FAULT"}
    if fault:
        e["DYNFRAC_FAULT"] = fault
    e.update(extra)
    return e


def dynfrac(*args, fault: str | None = None, timeout: float = 180, **kw) -> subprocess.CompletedProcess:
    """``python -m dynfrac ARGS`` to completion (stdout/stderr captured as text)."""
    return subprocess.run([sys.executable, "-m", "dynfrac", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env(fault), **kw)


def start(*args, fault: str | None = None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dynfrac", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env(fault))


def finish(procs: list[subprocess.Popen], timeout: float = 240) -> list[tuple[int, str]]:
    """Wait for several started processes; (returncode, stderr) of each."""
    errs = [p.communicate(timeout=timeout)[1] for p in procs]
    return [(p.returncode, e) for p, e in zip(procs, errs)]


def error_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith("dynfrac: error:")]


def assert_no_traceback(stderr: str) -> None:
    for bad in ("Traceback", "Exception ignored", "Warning:"):
        assert bad not in stderr, stderr


# --------------------------------------------------------------------------- comparisons
def complete_lines(path: Path) -> list[bytes]:
    data = path.read_bytes() if path.exists() else b""
    lines = data.splitlines(keepends=True)
    return lines[:-1] if lines and not lines[-1].endswith(b"\n") else lines


def last_checkpoint(run: Path):
    step, path = list_checkpoints(run / "checkpoints")[-1]
    return read_checkpoint(path)


def _extra(state) -> dict:
    return {k: v for k, v in state.extra.items() if k != "wall"}  # wall-clock time is not a result


def assert_same_results(ref: Path, run: Path) -> None:
    """timeseries.csv, the last checkpoint, fields.zarr and the summary's physics keys bit for bit."""
    try:
        assert (run / "timeseries.csv").read_bytes() == (ref / "timeseries.csv").read_bytes(), "timeseries.csv"
        (sa, _), (sb, _) = last_checkpoint(ref), last_checkpoint(run)
        assert sa.step == sb.step == FINAL_STEP
        for k, v in sa.arrays().items():
            assert v.dtype == getattr(sb, k).dtype and v.tobytes() == getattr(sb, k).tobytes(), f"checkpoint {k}"
        assert sa.dissipated == sb.dissipated and _extra(sa) == _extra(sb), "checkpoint scalars"
        fa, fb = open_fields(ref / "fields.zarr"), open_fields(run / "fields.zarr")
        assert fa.sizes == fb.sizes, "fields.zarr sizes"
        for k in ("phi", "ux", "uy", "vx", "vy", "time", "step", "x_offset"):
            assert fa[k].values.tobytes() == fb[k].values.tobytes(), f"fields.zarr {k}"
        ja, jb = (json.loads((x / "summary.json").read_text()) for x in (ref, run))
        for k in PHYSICS_KEYS:
            assert json.dumps(ja[k]) == json.dumps(jb[k]), f"summary {k}"
    except AssertionError:
        count("results lost")
        raise
    count("runs compared bitwise with the uninterrupted run")


def assert_prefix_of(ref: Path, run: Path) -> int:
    """What a stopped/killed run left is a correct prefix of the uninterrupted run (nothing wrong was
    ever written): complete time-series lines, committed field snapshots, and the newest checkpoint
    loads. Returns the step of the newest good checkpoint (-1 if none)."""
    lines, ref_lines = complete_lines(run / "timeseries.csv"), complete_lines(ref / "timeseries.csv")
    assert lines == ref_lines[: len(lines)], "a time-series row differs from the uninterrupted run"
    if (run / "fields.zarr" / ".zmetadata").exists():
        fa, fb = open_fields(ref / "fields.zarr"), open_fields(run / "fields.zarr")
        n = fb.sizes["time"]
        for k in ("phi", "ux", "uy", "vx", "vy", "step", "x_offset"):
            assert fa[k].values[:n].tobytes() == fb[k].values.tobytes(), f"snapshot {k} differs"
    ck = list_checkpoints(run / "checkpoints")
    if not ck:
        return -1
    state, _ = read_checkpoint(ck[-1][1])  # raises if the newest checkpoint is not usable
    for k, a in state.arrays().items():
        assert np.isfinite(a).all(), k
    return state.step
