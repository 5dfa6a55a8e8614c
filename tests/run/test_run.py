"""The main job end to end: outputs, resume bitwise after SIGINT and kill -9, bad input."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dynfrac.io import list_checkpoints, open_fields, read_checkpoint

HERE = Path(__file__).parent
TINY = HERE / "tiny.toml"


def dynfrac(*args, **kw):
    return subprocess.run([sys.executable, "-m", "dynfrac", *map(str, args)], capture_output=True, text=True,
                          timeout=kw.pop("timeout", 300), **kw)


def start(*args):
    return subprocess.Popen([sys.executable, "-m", "dynfrac", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait_for_checkpoints(run: Path, n: int, proc, timeout=120.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if (run / "checkpoints").is_dir() and len(list_checkpoints(run / "checkpoints")) >= n:
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.05)
    raise TimeoutError("no checkpoint appeared")


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run"
    r = dynfrac("run", TINY, "--out", out)
    assert r.returncode == 0, r.stderr
    return out


def final_state(run: Path):
    step, path = list_checkpoints(run / "checkpoints")[-1]
    return read_checkpoint(path)


def assert_same_results(a: Path, b: Path):
    assert (a / "timeseries.csv").read_bytes() == (b / "timeseries.csv").read_bytes()
    sa, ma = final_state(a)
    sb, mb = final_state(b)
    assert sa.step == sb.step
    for k, v in sa.arrays().items():
        assert np.array_equal(v, getattr(sb, k)), k
    assert sa.dissipated == sb.dissipated
    fa, fb = open_fields(a / "fields.zarr"), open_fields(b / "fields.zarr")
    assert list(fa["step"].values) == list(fb["step"].values)
    for k in ("phi", "ux", "uy", "vx", "vy"):
        assert np.array_equal(fa[k].values, fb[k].values), k
    ja, jb = (json.loads((x / "summary.json").read_text()) for x in (a, b))
    for k in ("status", "step", "t", "x_tip", "y_tip", "v", "v_max", "d_over_H", "dissipated"):
        assert ja[k] == jb[k], k


def test_short_default_run_writes_every_output(reference_run):
    out = reference_run
    for name in ("config.toml", "timeseries.csv", "fields.zarr", "checkpoints", "figures", "summary.json",
                 "version.json"):
        assert (out / name).exists(), name
    summ = json.loads((out / "summary.json").read_text())
    assert summ["status"] == "finished" and summ["step"] == 3000
    assert summ["relaxation"]["converged"]
    ts = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    assert len(ts) == 31 and ts["step"][-1] == 3000
    assert np.all(np.diff(ts["x_tip"]) >= -1e-9)  # the crack only advances
    assert ts["d_over_H"][-1] > 0.05  # it ran
    ds = open_fields(out / "fields.zarr")
    assert ds["phi"].dims == ("time", "y", "x") and ds.sizes["time"] >= 5
    assert float(ds["y"][0]) == pytest.approx(-5.0) and float(ds["y"][-1]) == pytest.approx(5.0)
    assert (out / "config.toml").read_text().count("[model]") == 1


def test_resume_after_sigint_and_kill9_is_bitwise_identical(reference_run, tmp_path):
    out = tmp_path / "run"
    # 1. SIGINT: the run checkpoints at the next tick and exits 130
    p = start("run", TINY, "--out", out)
    wait_for_checkpoints(out, 2, p)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode in (130, 0), err
    # 2. kill -9 twice at different moments, resuming each time
    for n in (3, 4):
        p = start("run", "--resume", out)
        alive = wait_for_checkpoints(out, n, p)
        if alive:
            time.sleep(0.02 * n)
            p.send_signal(signal.SIGKILL)
        p.communicate(timeout=120)
    r = dynfrac("run", "--resume", out)
    assert r.returncode == 0, r.stderr
    assert_same_results(reference_run, out)


def test_resume_refuses_a_changed_configuration(reference_run, tmp_path):
    import shutil

    out = tmp_path / "run"
    shutil.copytree(reference_run, out)
    r = dynfrac("run", "--resume", out, "--set", "model.beta=2.8")
    assert r.returncode == 2
    assert "model.beta" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("content,override,key", [
    ("[grid]\nheight = -1.0\n", None, "grid.height"),
    ("[grid]\nbogus = 1\n", None, "grid.bogus"),
    ("[model]\nbeta = 'fast'\n", None, "model.beta"),
    ("[model\nbeta = 1\n", None, "toml"),
    (None, "time.dt=0.5", "time.dt"),
    (None, "model.energy=rubber", "model.energy"),
    (None, "model.g_delta=1e-9", "model.g_delta"),  # below G_DELTA_MIN: refused when the parameters are made
])
def test_bad_configuration_exits_2_with_one_line_and_no_run_directory(tmp_path, content, override, key):
    args = ["run"]
    if content is not None:
        cfg = tmp_path / "bad.toml"
        cfg.write_text(content)
        args.append(cfg)
    if override:
        args += ["--set", override]
    out = tmp_path / "never"
    r = dynfrac(*args, "--out", out, timeout=120)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.strip().splitlines() if ln]
    assert len(lines) == 1, r.stderr
    assert key.lower() in lines[0].lower()
    assert not out.exists()


def test_unreadable_file_and_missing_backend(tmp_path):
    r = dynfrac("run", tmp_path / "missing.toml", "--out", tmp_path / "x")
    assert r.returncode == 2 and "missing.toml" in r.stderr and not (tmp_path / "x").exists()
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_ENABLE_CUDASIM"}
    r = dynfrac("run", TINY, "--backend", "cuda", "--out", tmp_path / "y", env=env)
    assert r.returncode == 2 and "cuda" in r.stderr.lower() and "Traceback" not in r.stderr
    assert not (tmp_path / "y").exists()


def test_g_delta_below_the_minimum_names_the_field_and_the_bound(tmp_path):
    r = dynfrac("run", TINY, "--set", "model.g_delta=1e-9", "--out", tmp_path / "never", timeout=120)
    assert r.returncode == 2 and not (tmp_path / "never").exists()
    assert r.stderr.strip() == ("dynfrac: error: model.g_delta: 1e-09 is unstable at any time step: must be ≥ 0.001 "
                                "with kinetic 'g_delta' and mass 'nodal' (nearly massless broken nodes diverge; see "
                                "validation/vanishing_mass.md)")


def test_the_backend_comes_from_the_configuration_only(tmp_path):
    """One door: ``run.backend`` (``--backend B`` is ``--set run.backend=B``), so config.toml says what ran;
    Simulation has no backend argument of its own. The run's clock is t = step · Δt."""
    from dynfrac.io import load_config
    from dynfrac.simulation import Simulation

    cfg = load_config(TINY, ["run.backend=reference", "run.max_steps=200"])
    with pytest.raises(TypeError):
        Simulation(cfg, None, backend="cpu", log=lambda m: None)
    sim = Simulation(cfg, None, log=lambda m: None)
    assert sim.backend == cfg.run.backend == "reference"
    assert sim.clock.dt == sim.dt == cfg.time.dt and sim.clock.at(150) == 150 * cfg.time.dt
    summary = sim.run()
    assert summary["backend"] == "reference" and summary["t"] == sim.clock.now(sim.state) == 200 * cfg.time.dt
    out = tmp_path / "run"
    r = dynfrac("run", TINY, "--backend", "reference", "--set", "run.max_steps=100", "--out", out)
    assert r.returncode == 0, r.stderr
    assert load_config(out / "config.toml").run.backend == "reference"
    assert json.loads((out / "summary.json").read_text())["backend"] == "reference"
