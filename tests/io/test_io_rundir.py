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
