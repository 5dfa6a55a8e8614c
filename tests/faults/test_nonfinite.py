"""A non-finite or runaway state stops the run (exit 3) with step, time and node in the message,
writes diagnostic_snapshot.npz, and never replaces the last good checkpoint with a bad one.

Policy (docs/RELIABILITY.md): ``--resume`` after such a stop restarts from the last good
checkpoint; the computation being deterministic, an unchanged configuration stops again at the
same step (it never continues past a non-finite state); a changed one needs ``--force``.

- A real blow-up at an accepted Δt: g_δ = 10⁻³ under 𝒲/Γ0 = 50 (grip strain 1.16) with Δt = 0.0056, just
  inside 0.9 × the light-mass limit (computed at F = I, at the grips' strain and laterally free beside a
  crack face — not at the larger local stretch and compression of the breaking strip, which is why
  ``time.dt = "auto"`` takes only 0.4 of it for the neo-Hookean): non-finite in the first tick (400 steps).
  (Kinetic 'one', β = 28, Δt = 0.15 under 𝒲/Γ0 = 50 used to be the recipe; the strain-aware elastic limit
  now refuses that Δt — 0.9 × 0.0896 is allowed — and at the allowed Δt that strip runs to d/H = 1.77.)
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
    assert s == step and abs(t - step * dt) <= 1e-5 * max(1.0, step * dt)  # the message prints 6 digits
    with np.load(run / "diagnostic_snapshot.npz") as z:
        assert int(z["step"]) == step and not np.isfinite(z[field][j, i])
        assert np.isfinite(z[field]).sum() < z[field].size  # the bad state itself, for a post-mortem
    return field, j, i


def real_blow_up_stops_and_resume_stops_again(tmp_path):
    tmp_path.mkdir()
    run = tmp_path / "run"
    from dynfrac.io import load_config

    over = ["model.g_delta=0.001", "loading.w_over_gamma0=50.0", "time.dt=0.0056", "time.phi_substeps=auto",
            "output.timeseries_every=400"]
    blow = tuple(x for o in over for x in ("--set", o))
    dt = load_config(STRIP, over).time.dt
    r = dynfrac("run", STRIP, "--out", run, *blow)
    check_stop(r, run, 400, dt=dt)
    (ck,) = list_checkpoints(run / "checkpoints")  # the initial state only: the bad one was not saved
    good = ck[1].read_bytes()
    state, _ = read_checkpoint(ck[1])
    assert state.step == 0 and all(np.isfinite(a).all() for a in state.arrays().values())
    r = dynfrac("run", "--resume", run)  # unchanged configuration: the same stop, nothing overwritten
    check_stop(r, run, 400, dt=dt)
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
