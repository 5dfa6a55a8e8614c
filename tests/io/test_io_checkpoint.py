"""Checkpoints: bitwise round trip, retention, corruption fallback, configuration guard."""
from __future__ import annotations

import errno
import os

import numpy as np
import pytest

from dynfrac.io import (
    CheckpointMismatch,
    CheckpointWarning,
    Config,
    OutputError,
    checkpoint_path,
    config_hash,
    list_checkpoints,
    load_config,
    load_latest_checkpoint,
    read_checkpoint,
    save_checkpoint,
)
from dynfrac.kernels.common import FIELDS, Grid, State


def _state(step: int, dtype=np.float64, seed=0, shape=(7, 11)) -> State:
    rng = np.random.default_rng(seed)
    s = State.zeros(Grid(shape[1], shape[0]), dtype=dtype)
    for k in FIELDS:
        setattr(s, k, rng.standard_normal(shape).astype(dtype))
    s.phi[0, 0] = np.nan  # odd values must survive too
    s.ux[1, 1] = -0.0
    s.uy[2, 2] = np.finfo(dtype).tiny / 4  # subnormal
    s.step = step
    s.dissipated = 0.1 + 0.2 + step * 1e-17
    return s


def _same_bits(a: State, b: State) -> bool:
    return all(
        getattr(a, k).dtype == getattr(b, k).dtype
        and getattr(a, k).shape == getattr(b, k).shape
        and getattr(a, k).tobytes() == getattr(b, k).tobytes()
        for k in FIELDS
    )


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_round_trip_is_bitwise(tmp_path, dtype):
    s = _state(1234, dtype)
    rng = np.random.default_rng(42)
    rng.standard_normal(5)  # advance it
    mt = np.random.Generator(np.random.MT19937(7))
    s.extra = {
        "rng": rng.bit_generator.state,  # PCG64: 128-bit Python ints
        "mt": mt.bit_generator.state,  # MT19937: a uint32 key array
        "tip": [1.5, 2.25],
        "x_offset": 0.30000000000000004,
        "treadmill_shifts": np.int64(17),
        "f32": np.float32(0.1),
    }
    path = save_checkpoint(tmp_path, s, {"note": "hello"}, keep=2)
    assert path == checkpoint_path(tmp_path, 1234) and path.name == "ckpt_000000001234.npz"
    state, meta = load_latest_checkpoint(tmp_path)
    assert _same_bits(state, s)
    assert state.dtype == np.dtype(dtype)
    assert state.step == 1234 and type(state.step) is int
    assert state.dissipated == s.dissipated
    assert meta["note"] == "hello" and meta["step"] == 1234
    # the restored generators continue the same streams
    g = np.random.default_rng()
    g.bit_generator.state = state.extra["rng"]
    assert np.array_equal(g.standard_normal(4), rng.standard_normal(4))
    g2 = np.random.Generator(np.random.MT19937())
    g2.bit_generator.state = state.extra["mt"]
    assert np.array_equal(g2.integers(0, 2**62, 4), mt.integers(0, 2**62, 4))
    assert state.extra["x_offset"] == 0.30000000000000004 and state.extra["treadmill_shifts"] == 17
    assert state.extra["f32"] == np.float32(0.1) and state.extra["f32"].dtype == np.float32


def test_keep_prunes_oldest_only_after_new_is_written(tmp_path, monkeypatch):
    for step in (100, 200, 300, 400):
        save_checkpoint(tmp_path, _state(step, seed=step), {}, keep=2)
    assert [s for s, _ in list_checkpoints(tmp_path)] == [300, 400]
    # a failed save (disk full at the rename) prunes nothing and leaves no temp file

    def enospc(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "replace", enospc)
    with pytest.raises(OutputError, match="ENOSPC"):
        save_checkpoint(tmp_path, _state(500), {}, keep=1)
    monkeypatch.undo()
    assert [s for s, _ in list_checkpoints(tmp_path)] == [300, 400]
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    state, _ = load_latest_checkpoint(tmp_path)
    assert state.step == 400


def test_stale_temp_files_are_cleaned(tmp_path):
    stale = tmp_path / ".ckpt_000000000100.npz.abc123.tmp"
    stale.write_bytes(b"half a checkpoint")
    save_checkpoint(tmp_path, _state(100), {}, keep=2)
    assert not stale.exists()


def _truncate(p):
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])


def _flip_byte_in_array_data(p):
    data = bytearray(p.read_bytes())
    data[len(data) // 3] ^= 0xFF
    p.write_bytes(bytes(data))


@pytest.mark.parametrize("damage", [_truncate, _flip_byte_in_array_data, lambda p: p.write_bytes(b"")])
def test_damaged_newest_falls_back_to_previous_and_reports(tmp_path, damage):
    good = _state(100, seed=1)
    save_checkpoint(tmp_path, good, {}, keep=3)
    save_checkpoint(tmp_path, _state(200, seed=2), {}, keep=3)
    newest = checkpoint_path(tmp_path, 200)
    damage(newest)
    with pytest.warns(CheckpointWarning, match="ckpt_000000000200"):
        res = load_latest_checkpoint(tmp_path)
    assert res.state.step == 100 and _same_bits(res.state, good)
    assert res.path == checkpoint_path(tmp_path, 100)
    assert any("ckpt_000000000200.npz" in m and "unusable" in m for m in res.report)
    # the bad file is set aside, so it no longer counts as a checkpoint
    assert not newest.exists() and newest.with_name(newest.name + ".corrupt").exists()
    assert [s for s, _ in list_checkpoints(tmp_path)] == [100]


def test_checksum_mismatch_detected_even_if_the_zip_is_intact(tmp_path):
    s = _state(100)
    p = save_checkpoint(tmp_path, s, {}, keep=1)
    # rewrite the file with the same meta but different array content
    with np.load(p) as z:
        content = {k: z[k].copy() for k in z.files}
    content["vx"][0, 0] += 1.0
    np.savez(p, **content)
    with pytest.raises(Exception, match="checksum"):
        read_checkpoint(p)
    with pytest.warns(CheckpointWarning, match="checksum"):
        assert load_latest_checkpoint(tmp_path) is None


def test_empty_or_missing_directory(tmp_path):
    assert load_latest_checkpoint(tmp_path) is None
    assert load_latest_checkpoint(tmp_path / "missing") is None


def test_config_mismatch_is_refused_unless_forced(tmp_path):
    a = Config()
    b = load_config(None, ["model.beta=2.8", "grid.width=100.0"])
    save_checkpoint(tmp_path, _state(100), {}, keep=2, config=a)
    # same configuration, or one that only differs in keys outside the hash: fine
    assert load_latest_checkpoint(tmp_path, expected_config=a).state.step == 100
    c = load_config(None, ["run.max_steps=10", "run.threads=2", "run.progress=false"])
    assert load_latest_checkpoint(tmp_path, expected_hash=config_hash(c)).state.step == 100
    with pytest.raises(CheckpointMismatch) as ei:
        load_latest_checkpoint(tmp_path, expected_config=b)
    assert ei.value.keys == ["model.beta", "grid.width", "setup.crack_length"]
    assert "model.beta" in str(ei.value) and "\n" not in str(ei.value)
    with pytest.raises(CheckpointMismatch):
        load_latest_checkpoint(tmp_path, expected_hash=config_hash(b))
    res = load_latest_checkpoint(tmp_path, expected_config=b, force=True)
    assert res.state.step == 100
    assert any("model.beta" in m and "force" in m for m in res.report)
    assert res.meta["config_hash"] == config_hash(a)
    assert "[model]" in res.meta["config_toml"]


def test_meta_that_is_not_json_serialisable(tmp_path):
    s = _state(1)
    s.extra = {"bad": object()}
    with pytest.raises(TypeError):
        save_checkpoint(tmp_path, s, {}, keep=1)
    assert list_checkpoints(tmp_path) == []


def test_an_older_versions_hash_of_the_same_configuration_resumes(tmp_path):
    """A checkpoint of an older dynfrac: another hash scheme, and a configuration without a key added since
    (model.mass, whose default is the old behaviour). Read today it equals the current configuration key for
    key, so it resumes (with a note); a configuration that really differs is still refused."""
    from dynfrac.config import config_to_toml

    a = Config()
    old = "\n".join(ln for ln in config_to_toml(a).splitlines() if not ln.startswith("mass"))
    assert "mass" not in old
    save_checkpoint(tmp_path, _state(100), {"config_hash": "0" * 16, "config_toml": old}, keep=2, config=a)
    res = load_latest_checkpoint(tmp_path, expected_config=a)
    assert res.state.step == 100 and any("older dynfrac" in m for m in res.report)
    with pytest.raises(CheckpointMismatch):
        load_latest_checkpoint(tmp_path, expected_config=load_config(None, ["model.beta=2.8"]))
