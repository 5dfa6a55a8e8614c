"""A non-finite or runaway state stops the run (exit 3) with step, time and node in the message,
writes diagnostic_snapshot.npz, and never replaces the last good checkpoint with a bad one.

Policy (docs/RELIABILITY.md): ``--resume`` after such a stop restarts from the last good
checkpoint; the computation being deterministic, an unchanged configuration stops again at the
same step (it never continues past a non-finite state); a changed one needs ``--force``.

- A real blow-up: kinetic 'one', β = 28 (so that the elastic CFL limit binds), Δt = 0.15 (0.87 × the
  limit computed for the unstrained material) under 𝒲/Γ0 = 50: the strained, breaking strip is stiffer than
  the limit assumes and goes non-finite in the first tick (400 steps). (Until φ was clamped at 0, kinetic
  'one' at 𝒲/Γ0 = 200 and the default Δt did; that no longer blows up.)
- An injected one, mid-run: the ``nan-at-step`` fault puts a NaN into v_x at the centre node; the
  run directory left behind is a correct prefix of the uninterrupted run, and resuming without the
  fault ends bit for bit equal to it — the good checkpoint was kept and not polluted.
"""
import re
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from faultkit import STRIP, assert_no_traceback, assert_prefix_of, assert_same_results, count, dynfrac, error_lines

from dynfrac.io import list_checkpoints, read_checkpoint

STOP = re.compile(r"^run stopped: non-finite (\w+) at step (\d+), t = ([0-9.e+-]+) ξ/c_s, node \(j=(\d+), i=(\d+)\) "
                  r"x = [0-9.e+-]+ ξ, y = [0-9.e+-]+ ξ; the last good checkpoint is kept; snapshot in \S+$")


def stop_line(stderr: str):
    lines = [ln for ln in stderr.splitlines() if ln.startswith("run stopped:")]
    assert len(lines) == 1, stderr
    m = STOP.match(lines[0])
    assert m, lines[0]
    return m.group(1), int(m.group(2)), float(m.group(3)), int(m.group(4)), int(m.group(5))


def check_stop(r, run, step, dt=8e-4):
    assert r.returncode == 3, r.stderr
    assert_no_traceback(r.stderr)
    assert not error_lines(r.stderr)
    field, s, t, j, i = stop_line(r.stderr)
    assert s == step and abs(t - step * dt) < 1e-9
    with np.load(run / "diagnostic_snapshot.npz") as z:
        assert int(z["step"]) == step and not np.isfinite(z[field][j, i])
        assert np.isfinite(z[field]).sum() < z[field].size  # the bad state itself, for a post-mortem
    return field, j, i


def real_blow_up_stops_and_resume_stops_again(tmp_path):
    tmp_path.mkdir()
    run = tmp_path / "run"
    blow = ("--set", "model.kinetic=one", "--set", "model.beta=28", "--set", "time.dt=0.15",
            "--set", "loading.w_over_gamma0=50.0", "--set", "output.timeseries_every=400")
    r = dynfrac("run", STRIP, "--out", run, *blow)
    check_stop(r, run, 400, dt=0.15)
    (ck,) = list_checkpoints(run / "checkpoints")  # the initial state only: the bad one was not saved
    good = ck[1].read_bytes()
    state, _ = read_checkpoint(ck[1])
    assert state.step == 0 and all(np.isfinite(a).all() for a in state.arrays().values())
    r = dynfrac("run", "--resume", run)  # unchanged configuration: the same stop, nothing overwritten
    check_stop(r, run, 400, dt=0.15)
    assert [c[0] for c in list_checkpoints(run / "checkpoints")] == [0] and ck[1].read_bytes() == good
    count("non-finite stops", 2)


def injected_nan_mid_run_keeps_the_good_checkpoint(reference_run, tmp_path):
    tmp_path.mkdir()
    run = tmp_path / "run"
    r = dynfrac("run", STRIP, "--out", run, fault="nan-at-step:1250")
    field, j, i = check_stop(r, run, 1300)
    assert (field, j, i) == ("vx", 13, 25)  # the centre node of 27 × 51
    assert [c[0] for c in list_checkpoints(run / "checkpoints")] == [1100, 1200]
    assert assert_prefix_of(reference_run, run) == 1200
    assert int((run / "timeseries.csv").read_text().splitlines()[-1].split(",")[0]) == 1200  # no bad row
    r = dynfrac("run", "--resume", run)
    assert r.returncode == 0, r.stderr
    assert_no_traceback(r.stderr)
    assert_same_results(reference_run, run)
    count("non-finite stops", 1)


def test_nonfinite_stops_real_and_injected(reference_run, tmp_path):
    """Both scenarios side by side (independent run directories)."""
    with ThreadPoolExecutor(2) as pool:
        jobs = [pool.submit(real_blow_up_stops_and_resume_stops_again, tmp_path / "blow"),
                pool.submit(injected_nan_mid_run_keeps_the_good_checkpoint, reference_run, tmp_path / "nan")]
        for j in jobs:
            j.result()
