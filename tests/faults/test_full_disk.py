"""A full disk ends the run with one clear line (exit 4), keeps everything written so far, and
``--resume`` after freeing space ends bit for bit equal to the uninterrupted run.

- A real full filesystem: the run directory on a size-limited tmpfs (``mount -t tmpfs``; needs
  root — skipped with the reason otherwise) whose free space a ballast file shrinks to 420 kB (the run needs ~700 kB);
  freeing space = deleting the ballast.
- A simulated one, where mounting is impossible or to aim at each writer in turn: the
  ``enospc-after-bytes:B:PATH`` fault (dynfrac/simulation.py) makes writes to PATH fail with ENOSPC
  after B bytes, in the middle of a write: a time-series row, a checkpoint, a field snapshot,
  resuming after each.
"""
import os
import subprocess

import pytest
from faultkit import STRIP, assert_no_traceback, assert_prefix_of, assert_same_results, count, dynfrac, error_lines


def check_full_disk_stop(r, run, reference_run, names: str | None = None) -> int:
    """Exit 4, one error line naming the cause (and the file), nothing half-written, a good prefix."""
    assert r.returncode == 4, r.stderr
    assert_no_traceback(r.stderr)
    (line,) = error_lines(r.stderr)
    assert "No space left on device" in line, line
    if names is not None:
        assert names in line, line
    leftovers = [p for p in run.rglob("*") if p.name.endswith((".tmp", ".partial"))]
    assert not leftovers, leftovers
    step = assert_prefix_of(reference_run, run)
    assert step >= 0, "no checkpoint survived"
    return step


@pytest.fixture
def small_disk(tmp_path):
    d = tmp_path / "disk"
    d.mkdir()
    try:
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(d)], capture_output=True,
                           text=True, timeout=30)
        why = r.stderr.strip() or f"exit {r.returncode}"
    except (OSError, subprocess.SubprocessError) as exc:
        r, why = None, str(exc)
    if r is None or r.returncode != 0:
        pytest.skip(f"cannot mount a size-limited tmpfs ({why}); test_simulated_full_disk covers ENOSPC")
    try:
        yield d
    finally:
        subprocess.run(["umount", "-l", str(d)], capture_output=True, timeout=30)


def test_full_tmpfs_then_resume_after_freeing_space(reference_run, small_disk):
    run, ballast = small_disk / "run", small_disk / "ballast"
    st = os.statvfs(small_disk)
    ballast.write_bytes(bytes(st.f_bavail * st.f_frsize - 420_000))
    r = dynfrac("run", STRIP, "--out", run)
    step = check_full_disk_stop(r, run, reference_run)
    assert 0 <= step < 2000
    ballast.unlink()
    r = dynfrac("run", "--resume", run)
    assert r.returncode == 0, r.stderr
    assert_no_traceback(r.stderr)
    assert_same_results(reference_run, run)
    count("full disks survived", 1)
    count("full disks survived: real (tmpfs)", 1)


SIMULATED = [  # (fault, the file named in the error line); each resumes the run left by the previous
    ("enospc-after-bytes:2000:timeseries.csv", "timeseries.csv"),
    ("enospc-after-bytes:400000:ckpt_", "ckpt_"),
    ("enospc-after-bytes:150000:fields.zarr", "fields.zarr"),
]


def test_simulated_full_disk_in_every_writer_then_resume(reference_run, tmp_path):
    run = tmp_path / "run"
    steps = []
    for n, (fault, names) in enumerate(SIMULATED):
        args = ("run", STRIP, "--out", run) if n == 0 else ("run", "--resume", run)
        r = dynfrac(*args, fault=fault)
        steps.append(check_full_disk_stop(r, run, reference_run, names))
    assert steps == sorted(steps) and steps[-1] < 2000, steps  # each stop is later than the one before
    r = dynfrac("run", "--resume", run)
    assert r.returncode == 0, r.stderr
    assert_no_traceback(r.stderr)
    assert_same_results(reference_run, run)
    count("full disks survived", len(SIMULATED))
    count("full disks survived: simulated (ENOSPC in each writer)", len(SIMULATED))
