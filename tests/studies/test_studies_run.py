"""Running sweeps: local processes and a real Dask LocalCluster give identical tables; failed points
are recorded while the others finish; a sweep killed with SIGKILL continues without redoing points."""
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from studykit import dynfrac_cli, write_sweep
from dynfrac.studies import open_results, read_results_csv, run_sweep

AXES_2x2 = '"loading.w_over_gamma0" = [1.5, 2.0]\n"model.beta" = [0.28, 2.8]\n'


@pytest.fixture(scope="module")
def sweep_2x2(tmp_path_factory):
    return write_sweep(tmp_path_factory.mktemp("sweep") / "tiny.toml", AXES_2x2)


@pytest.fixture(scope="module")
def local_run(sweep_2x2, tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "out"
    res = run_sweep(sweep_2x2, out, executor="local", workers=2, log=lambda m: None)
    return out, res


@pytest.fixture(scope="module")
def dask_run(sweep_2x2, tmp_path_factory):
    from distributed import LocalCluster

    out = tmp_path_factory.mktemp("dask") / "out"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        res = run_sweep(sweep_2x2, out, executor="dask", dask_address=cluster.scheduler_address, log=lambda m: None)
        n_workers = len(cluster.scheduler_info["workers"])
    return out, res, n_workers


def test_local_executor_runs_every_point_in_worker_processes(local_run):
    out, res = local_run
    assert res.ok and res.counts == {"finished": 4}
    rows = read_results_csv(out / "results.csv")
    assert [r["index"] for r in rows] == ["0", "1", "2", "3"]
    assert [(r["loading.w_over_gamma0"], r["model.beta"]) for r in rows] == [
        ("1.5", "0.28"), ("1.5", "2.8"), ("2.0", "0.28"), ("2.0", "2.8")]
    for r in rows:
        assert r["status"] == "finished" and r["steps"] == "200" and r["error"] == ""
        pdir = out / "points" / r["point"]
        s = json.loads((pdir / "summary.json").read_text())
        assert s["status"] == "finished" and s["step"] == 200 and float(r["v_max"]) == s["v_max"]
        cfg = (pdir / "config.toml").read_text()
        assert f"w_over_gamma0 = {r['loading.w_over_gamma0']}" in cfg and f"beta = {r['model.beta']}" in cfg
        pj = json.loads((pdir / "point.json").read_text())
        assert pj["pid"] != os.getpid()  # ran in a worker process, not here
    assert len({json.loads((out / "points" / r["point"] / "point.json").read_text())["pid"] for r in rows}) >= 1
    # physics differs across the points (the values really reached the runs)
    assert len({r["d_over_H"] for r in rows}) == 4


def test_dask_and_local_tables_are_identical(local_run, dask_run):
    lout, _ = local_run
    dout, dres, n_workers = dask_run
    assert n_workers == 2
    assert dres.ok and dres.counts == {"finished": 4}
    assert (lout / "results.csv").read_bytes() == (dout / "results.csv").read_bytes()
    a, b = open_results(lout), open_results(dout)
    a.attrs.pop("out_dir")
    b.attrs.pop("out_dir")
    assert a.identical(b)
    assert a["v_max"].dims == ("loading.w_over_gamma0", "model.beta")
    assert a["status"].values.tolist() == [["finished"] * 2] * 2
    assert np.isfinite(a["v_max"].values).all()
    # the per-point work ran on Dask workers (their pids are neither ours nor the local pool's)
    dpids = {json.loads(p.read_text())["pid"] for p in (dout / "points").glob("*/point.json")}
    lpids = {json.loads(p.read_text())["pid"] for p in (lout / "points").glob("*/point.json")}
    assert os.getpid() not in dpids and not dpids & lpids
    assert (dout / "timings.csv").is_file()


def test_failing_points_are_recorded_and_the_others_finish(sweep_file, tmp_path, monkeypatch):
    f = sweep_file('"time.dt" = [8e-4, 1.0]\n"setup.seed" = [1, 2]\n')
    out = tmp_path / "out"
    import dynfrac.simulation as sim_mod

    real_run = sim_mod.Simulation.run

    def run_or_fail(self):
        if self.cfg.setup.seed == 2:
            raise RuntimeError("simulated crash in the run")
        return real_run(self)

    monkeypatch.setattr(sim_mod.Simulation, "run", run_or_fail)
    lines = []
    res = run_sweep(f, out, executor="serial", log=lines.append)
    rows = {int(r["index"]): r for r in read_results_csv(out / "results.csv")}
    assert rows[0]["status"] == "finished" and rows[0]["steps"] == "200"
    assert rows[1]["status"] == "error" and rows[1]["error"] == "RuntimeError: simulated crash in the run"
    for i in (2, 3):  # time.dt = 1.0: rejected by the configuration, never run
        assert rows[i]["status"] == "invalid"
        assert rows[i]["error"].startswith("time.dt: 1 is unstable"), rows[i]["error"]
        assert not (out / "points" / rows[i]["point"] / "config.toml").exists()
        assert (out / "points" / rows[i]["point"] / "error.txt").read_text().startswith("invalid configuration: time.dt")
    err = (out / "points" / rows[1]["point"] / "error.txt").read_text()
    assert err.startswith("RuntimeError: simulated crash in the run") and "Traceback" in err
    assert {r["index"] for r in res.failed} == {1, 2, 3}
    assert sum("error: RuntimeError" in m for m in lines) == 1 and sum("invalid: time.dt" in m for m in lines) == 2
    # fixed: a rerun runs only the failed point and clears its error
    monkeypatch.setattr(sim_mod.Simulation, "run", real_run)
    before = (out / "points" / rows[0]["point"] / "summary.json").stat().st_mtime_ns
    res2 = run_sweep(f, out, executor="serial", log=lambda m: None)
    assert res2.skipped == [0] and res2.ran == [1]
    assert not (out / "points" / rows[1]["point"] / "error.txt").exists()
    assert [r["status"] for r in res2.rows] == ["finished", "finished", "invalid", "invalid"]
    assert (out / "points" / rows[0]["point"] / "summary.json").stat().st_mtime_ns == before


def test_cli_reports_failed_points_with_exit_3(sweep_file, tmp_path):
    # every value out of range: the sweep file itself is fine, so the points are recorded (exit 3, not 2)
    f = sweep_file('"grid.spacing" = [-1.0, 6.0]\n', filename="bad_points.toml")
    r = dynfrac_cli("sweep", f, "--workers", "1")
    assert r.returncode == 3, r.stderr
    assert "invalid: grid.spacing: must be > 0 and ≤ 5, got -1.0" in r.stderr
    assert "invalid: grid.spacing: must be > 0 and ≤ 5, got 6.0" in r.stderr
    rows = read_results_csv(tmp_path / "bad_points" / "results.csv")  # default --out: beside the file
    assert [r_["status"] for r_ in rows] == ["invalid", "invalid"]
    assert rows[0]["error"] == "grid.spacing: must be > 0 and ≤ 5, got -1.0"


def _finished(out: Path) -> dict:
    """{point: summary.json mtime} of the points done (run, analysed, point.json written last)."""
    done = {}
    for pj in (out / "points").glob("*/point.json"):
        s = pj.parent / "summary.json"
        try:
            if json.loads(s.read_text())["status"] == "finished":
                done[s.parent.name] = s.stat().st_mtime_ns
        except (OSError, ValueError, KeyError):
            pass
    return done


def test_sigkilled_sweep_continues_without_redoing_finished_points(sweep_file, tmp_path):
    f = sweep_file('"setup.seed" = [1, 2, 3]\n', max_steps=2000, base_extra="output.checkpoint_every = 400\n",
                   filename="kill.toml")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "dynfrac", "sweep", str(f), "--out", str(out), "--workers", "1"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    # kill once point 0 is done and point 1 has checkpointed past its start
    while not (_finished(out) and _checkpointed(out, exclude=_finished(out))):
        assert proc.poll() is None, proc.stderr.read()
        assert time.time() - t0 < 180, "no point finished"
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    proc.stderr.close()
    done_before = _finished(out)
    assert 1 <= len(done_before) < 3, "the sweep must be killed in the middle"
    running = [p for p in (out / "points").iterdir() if p.name not in done_before and (p / "log.txt").is_file()]
    assert len(running) == 1
    # the worker running that point dies with the sweep (SIGTERM at the parent's death): it stops at its
    # next tick with a checkpoint, so nothing keeps writing into the sweep directory
    pid = int(re.findall(r"\(pid (\d+),", (running[0] / "log.txt").read_text())[-1])
    t1 = time.time()
    while _alive(pid):
        assert time.time() - t1 < 30, f"orphaned worker {pid} still running"
        time.sleep(0.05)
    assert "run interrupted: signal SIGTERM" in (running[0] / "log.txt").read_text()
    stopped = json.loads((running[0] / "summary.json").read_text())
    assert stopped["status"] == "interrupted" and 0 < stopped["step"] < 2000
    r = dynfrac_cli("sweep", f, "--out", out, "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("already finished (skipped)") == len(done_before)
    after = _finished(out)
    assert len(after) == 3
    for name, mtime in done_before.items():
        assert after[name] == mtime, f"{name} was run again"
        assert json.loads((out / "points" / name / "point.json").read_text())["sessions"] == 1
    rows = read_results_csv(out / "results.csv")
    assert [r_["status"] for r_ in rows] == ["finished"] * 3 and all(r_["steps"] == "2000" for r_ in rows)
    log = (running[0] / "log.txt").read_text()
    assert f"resuming from ckpt_{stopped['step']:012d}.npz" in log  # continued, not restarted
    assert json.loads((running[0] / "point.json").read_text())["sessions"] == 2  # killed session + resumed one
    summary = json.loads((running[0] / "summary.json").read_text())
    assert summary["steps_this_session"] == 2000 - stopped["step"]


def _checkpointed(out: Path, exclude) -> bool:
    for c in (out / "points").glob("*/checkpoints"):
        if c.parent.name not in exclude and any(int(p.stem.split("_")[1]) >= 400 for p in c.glob("ckpt_*.npz")):
            return True
    return False


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (already exited, not yet reaped) counts as gone
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False
