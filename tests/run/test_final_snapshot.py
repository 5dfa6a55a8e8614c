"""The end of every run is in fields.zarr; speeds only where the 1 ξ/c_s window is full; "auto" snapshot interval.

Tiny runs in process (tests/run/tiny.toml on a 0.4ξ grid, one thread): a few seconds each.
"""
import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from dynfrac import Simulation, load_config
from dynfrac.io import list_checkpoints, open_fields, read_checkpoint, read_timeseries
from dynfrac.diagnostics.tip import VELOCITY_WINDOW

TINY = Path(__file__).parent / "tiny.toml"

SMALL = ["grid.spacing=0.4", "run.threads=1"]


def _run(out, *overrides, resume=False, patch=None):
    cfg = load_config(TINY, [*SMALL, *overrides])
    sim = Simulation(cfg, out, resume=resume, log=lambda m: None)
    if patch is not None:
        patch(sim)
    return sim, sim.run()


def _last_checkpoint(run):
    return read_checkpoint(list_checkpoints(run / "checkpoints")[-1][1])[0]


def test_stop_rule_off_schedule_writes_the_final_state_once(tmp_path):
    out = tmp_path / "run"
    _, s = _run(out, "run.max_steps=1350")  # snapshots due every 0.4 ξ/c_s = 500 steps; the end is off schedule
    assert s["status"] == "finished" and s["step"] == 1350 and s["fields_every"] == 0.4
    ds = open_fields(out / "fields.zarr")
    assert list(ds["step"].values) == [0, 500, 1000, 1350]
    assert float(ds["time"][-1]) == pytest.approx(1350 * 8e-4)
    state = _last_checkpoint(out)
    assert state.step == 1350
    for k in ("phi", "ux", "uy", "vx", "vy"):
        assert np.array_equal(ds[k].values[-1], getattr(state, k)), k
    # the model parameters and the configuration are in the store's attributes
    assert ds.attrs["config_hash"] == s["config_hash"] and ds.attrs["model"] == json.loads(json.dumps(s["model"]))
    from dynfrac.io import config_from_toml, config_hash

    assert config_hash(config_from_toml(ds.attrs["config"])) == s["config_hash"]

    # speeds: blank (NaN) until the window is full, finite after; every consumer copes
    lines = (out / "timeseries.csv").read_text().splitlines()
    col = lines[0].split(",").index("v")
    ts = read_timeseries(out / "timeseries.csv")
    early = ts["t"] < VELOCITY_WINDOW - 1e-9
    assert early.sum() == 13 and all(ln.split(",")[col] == "" for ln in lines[1:][:13])
    assert np.isnan(ts["v"][early]).all() and np.isfinite(ts["v"][~early]).all()
    assert 0.0 < np.nanmax(ts["v"]) < 1.5  # not the 3.14 c_s of an unfilled window
    from dynfrac.analysis import analyze_run
    from dynfrac.plots import run_figures

    paths = run_figures(out)
    assert {p.name for p in paths} >= {"velocity.png", "phi_undeformed.png"}
    an = analyze_run(out)
    assert an["analysis"]["source"]["step"] == 1350


def test_signal_snapshot_then_resume_gives_the_uninterrupted_store(tmp_path):
    ref = tmp_path / "ref"
    _run(ref, "run.max_steps=1500")

    out = tmp_path / "run"

    def sigterm_at_step_700(sim):
        orig = sim._update_progress

        def hook(bar, row, n, dt_wall):
            if row["step"] == 700:
                os.kill(os.getpid(), signal.SIGTERM)  # deferred by the run loop to the tick boundary
            return orig(bar, row, n, dt_wall)

        sim._update_progress = hook

    _, s = _run(out, "run.max_steps=1500", patch=sigterm_at_step_700)
    assert s["status"] == "interrupted" and s["step"] == 700
    assert list(open_fields(out / "fields.zarr")["step"].values) == [0, 500, 700]  # the interrupted state
    _, s = _run(out, "run.max_steps=1500", resume=True)  # the off-schedule snapshot is dropped on resume
    assert s["status"] == "finished"
    a, b = open_fields(ref / "fields.zarr"), open_fields(out / "fields.zarr")
    assert list(b["step"].values) == list(a["step"].values) == [0, 500, 1000, 1500]
    for k in ("phi", "ux", "uy", "vx", "vy", "x_offset"):
        assert np.array_equal(a[k].values, b[k].values), k
    assert (ref / "timeseries.csv").read_bytes() == (out / "timeseries.csv").read_bytes()


def test_wall_clock_limit_writes_the_final_state_and_auto_interval_survives_resume(tmp_path):
    out = tmp_path / "run"
    # "auto" with no step or time limit: 1.5 H at 0.8 c_s = 18.75 ξ/c_s → 0.94 ξ/c_s between snapshots
    _, s = _run(out, "run.max_steps=100000", 'output.fields_every="auto"', "run.wall_clock_limit=1.0")
    assert s["status"] == "wall-clock-limit" and 0 < s["step"] < 100000 and s["fields_every"] == 0.94
    steps = list(open_fields(out / "fields.zarr")["step"].values)
    assert steps[-1] == s["step"] == _last_checkpoint(out).step and len(set(steps)) == len(steps)
    # resumed with a step limit that alone would give 0.06 → 0.08: the run keeps the interval it started with
    end = s["step"] + 300
    _, s = _run(out, f"run.max_steps={end}", 'output.fields_every="auto"', resume=True)
    assert s["status"] == "finished" and s["step"] == end and s["fields_every"] == 0.94
    ds = open_fields(out / "fields.zarr")
    assert ds.attrs["fields_every"] == 0.94 and int(ds["step"][-1]) == end
    t = ds["time"].values[1:-1]  # the scheduled ones: the first tick at or past each multiple of 0.94
    assert np.all((t / 0.94) % 1.0 < 0.08 / 0.94 + 1e-9)


def test_auto_interval_gives_about_twenty_frames(tmp_path):
    out = tmp_path / "run"
    assert load_config(None).output.fields_every == "auto"
    # tiny.toml pins fields_every = 0.4; back to "auto" with run.max_time = 1.6: 1.6 / 20 = 0.08 (one tick)
    _, s = _run(out, "run.max_steps=100000", 'output.fields_every="auto"', "run.max_time=1.6")
    assert s["fields_every"] == pytest.approx(0.08) and s["step"] == 2000
    ds = open_fields(out / "fields.zarr")
    assert ds.sizes["time"] == 21 and np.allclose(np.diff(ds["time"].values), 0.08)
    assert json.loads((out / "summary.json").read_text())["fields_every"] == pytest.approx(0.08)
