"""Run directory: layout, config.toml, version.json, summary, refusal of a different configuration."""
from __future__ import annotations

import json

import numpy as np
import pytest

from dynfrac.io import Config, ConfigMismatch, RunDirectory, config_hash, load_config


def test_create_layout(tmp_path):
    cfg = load_config(None, ["model.beta=2.8"])
    rd = RunDirectory.create(tmp_path / "run", cfg, command_line=["dynfrac", "run", "--set", "model.beta=2.8"])
    assert rd.path.is_dir() and rd.checkpoints.is_dir() and rd.figures.is_dir()
    assert rd.exists()
    assert rd.load_config() == cfg
    v = json.loads(rd.version.read_text())
    assert v["command_line"] == ["dynfrac", "run", "--set", "model.beta=2.8"]
    assert v["numpy"] == np.__version__ and "numba" in v and v["dynfrac"]
    assert v["config_hash"] == config_hash(cfg) and len(v["sessions"]) == 1
    assert rd.timeseries.name == "timeseries.csv" and rd.fields.name == "fields.zarr"
    assert rd.summary.name == "summary.json"


def test_plain_constructor_has_no_side_effects(tmp_path):
    rd = RunDirectory(tmp_path / "nothing")
    assert not rd.path.exists() and not rd.exists() and rd.read_summary() is None


def test_requires_a_validated_config(tmp_path):
    with pytest.raises(TypeError):
        RunDirectory.create(tmp_path / "run", {"model": {"beta": 1.0}})
    assert not (tmp_path / "run").exists()


def test_summary_is_written_atomically(tmp_path):
    rd = RunDirectory.create(tmp_path / "run", Config())
    rd.write_summary({"v_max": np.float64(0.91), "state": "straight", "tips": np.array([1.0, 2.0])})
    assert rd.read_summary() == {"v_max": 0.91, "state": "straight", "tips": [1.0, 2.0]}
    assert not [p for p in rd.path.iterdir() if p.name.endswith(".tmp")]


def test_reopen_same_config_and_refuse_a_different_one(tmp_path):
    path = tmp_path / "run"
    RunDirectory.create(path, Config())
    # same physics (only keys outside the hash changed): fine, a second session is recorded
    rd = RunDirectory.create(path, load_config(None, ["run.threads=2"]))
    assert len(json.loads(rd.version.read_text())["sessions"]) == 2
    other = load_config(None, ["model.beta=2.8"])
    with pytest.raises(ConfigMismatch) as ei:
        RunDirectory.create(path, other)
    assert ei.value.keys == ["model.beta"]
    assert rd.load_config().model.beta == 0.28  # untouched
    rd = RunDirectory.create(path, other, force=True)
    assert rd.load_config().model.beta == 2.8
    backups = list(path.glob("config.replaced-*.toml"))
    assert len(backups) == 1 and load_config(backups[0]).model.beta == 0.28


# --------------------------------------------------------------------------- the run-directory contract
def _tree(root):
    import hashlib
    import os
    from pathlib import Path

    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            out[str(p.relative_to(root))] = "dir" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def test_classify_run_dir(tmp_path):
    from dynfrac.io.rundir import classify_run_dir

    assert classify_run_dir(tmp_path / "absent") == "absent"
    (tmp_path / "file").write_text("x")
    assert classify_run_dir(tmp_path / "file") == "not-a-directory"
    e = tmp_path / "empty"
    e.mkdir()
    assert classify_run_dir(e) == "empty"
    # what a start killed before config.toml leaves: empty checkpoints/ and figures/, a temporary file
    (e / "checkpoints").mkdir()
    (e / "figures").mkdir()
    (e / ".config.toml.123.tmp").write_text("half")
    assert classify_run_dir(e) == "empty"
    (e / "figures" / "mine.png").write_bytes(b"png")
    assert classify_run_dir(e) == "other"
    o = tmp_path / "other"
    o.mkdir()
    (o / "notes.txt").write_text("x")
    assert classify_run_dir(o) == "other"
    RunDirectory.create(tmp_path / "run", Config())
    assert classify_run_dir(tmp_path / "run") == "run"


def test_plan_run_dir_refusals_write_nothing(tmp_path):
    from dynfrac.io.rundir import RunDirRefused, plan_run_dir

    cfg = Config()
    assert plan_run_dir(tmp_path / "new", cfg).action == "new" and not (tmp_path / "new").exists()
    with pytest.raises(RunDirRefused, match="no dynfrac run to resume"):
        plan_run_dir(tmp_path / "new", cfg, resume=True)
    o = tmp_path / "other"
    o.mkdir()
    (o / "data.csv").write_text("1,2\n")
    for kw in ({}, {"force": True}, {"resume": True}, {"resume": True, "force": True}):
        with pytest.raises(RunDirRefused, match="not a dynfrac run directory"):
            plan_run_dir(o, cfg, **kw)
    run = tmp_path / "run"
    RunDirectory.create(run, cfg)
    before = _tree(run)
    with pytest.raises(RunDirRefused, match="use --resume to continue, --force to start over"):
        plan_run_dir(run, load_config(None, ["run.max_steps=10"]))  # a stopping rule: the same run
    with pytest.raises(ConfigMismatch) as ei:
        plan_run_dir(run, load_config(None, ["model.beta=2.8", "damping.eta=0.1"]))
    assert sorted(ei.value.keys) == ["damping.eta", "model.beta"]
    assert "--force" in str(ei.value) and "\n" not in str(ei.value)
    with pytest.raises(ConfigMismatch, match="model.beta"):
        plan_run_dir(run, load_config(None, ["model.beta=2.8"]), resume=True)
    assert plan_run_dir(run, cfg, resume=True).action == "resume"
    assert plan_run_dir(run, load_config(None, ["model.beta=2.8"]), resume=True, force=True).keys == ["model.beta"]
    assert _tree(run) == before and sorted(p.name for p in tmp_path.iterdir()) == ["other", "run"]


def test_force_plan_moves_the_run_aside_and_never_deletes(tmp_path, monkeypatch):
    from dynfrac.io.rundir import RunDirRefused, plan_run_dir

    run = tmp_path / "run"
    RunDirectory.create(run, Config())
    (run / "checkpoints" / "ckpt_000000000100.npz").write_bytes(b"not really")
    before = _tree(run)
    plan = plan_run_dir(run, load_config(None, ["model.beta=2.8"]), force=True)
    assert plan.action == "restart" and plan.keys == ["model.beta"] and run.exists()  # planning wrote nothing
    said = []
    dest = plan.apply(log=said.append)
    assert not run.exists() and dest.parent == tmp_path and dest.name.startswith("run.old-")
    assert _tree(dest) == before
    assert len(said) == 1 and str(dest) in said[0] and "model.beta" in said[0]
    assert plan.apply() == dest  # applying twice moves nothing more
    # a second forced restart in the same second gets its own name
    RunDirectory.create(run, Config())
    again = plan_run_dir(run, Config(), force=True)
    assert again.aside_path() != dest and again.apply() != dest and dest.exists()
    # --force never moves the directory the command runs in (or one above it)
    RunDirectory.create(run, Config())
    monkeypatch.chdir(run / "figures")
    with pytest.raises(RunDirRefused, match="current directory"):
        plan_run_dir(run, Config(), force=True)
    assert run.is_dir()


def test_simulation_refuses_an_earlier_run_before_writing(tmp_path):
    """Python API: Simulation(cfg, DIR) without resume on a directory with checkpoints raises before
    version.json or config.toml is touched."""
    from dynfrac.io.rundir import RunDirRefused
    from dynfrac.simulation import Simulation

    cfg = load_config(None, ["grid.height=10", "grid.width=20"])
    run = tmp_path / "run"
    RunDirectory.create(run, cfg)
    (run / "checkpoints" / "ckpt_000000000100.npz").write_bytes(b"x")
    before = _tree(run)
    for c in (cfg, load_config(None, ["grid.height=10", "grid.width=20", "model.beta=2.8"])):
        with pytest.raises(RunDirRefused, match="use --resume to continue"):
            Simulation(c, run, force=True, log=lambda m: None)
        assert _tree(run) == before
