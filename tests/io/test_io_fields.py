"""Field snapshots: xarray layout, coordinates, truncation, and survival of a kill mid-snapshot."""
from __future__ import annotations

import warnings

import numpy as np
import pytest
import xarray as xr
import zarr

from dynfrac.io import SNAPSHOT_FIELDS, FieldWriter, OutputError, open_fields
from dynfrac.io import fields as fields_mod

NY, NX, DX = 6, 9, 0.2


def _snap(k: int) -> dict:
    rng = np.random.default_rng(k)
    return {name: rng.standard_normal((NY, NX)) for name in SNAPSHOT_FIELDS}


def _open(path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # consolidated metadata present: no fallback warning
        return xr.open_zarr(path)


def _write(path, steps, dtype=np.float32):
    w = FieldWriter(path, (NY, NX), DX, dtype)
    for k, s in enumerate(steps):
        w.append(_snap(k), time=s * 8e-4, step=s, x_offset=k * DX)
    return w


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_xarray_layout_and_coordinates(tmp_path, dtype):
    p = tmp_path / "fields.zarr"
    _write(p, [100, 200, 300], dtype)
    ds = _open(p)
    assert dict(ds.sizes) == {"time": 3, "y": NY, "x": NX}
    for name in SNAPSHOT_FIELDS:
        assert ds[name].dims == ("time", "y", "x") and ds[name].dtype == np.dtype(dtype)
    np.testing.assert_array_equal(ds.x.values, np.arange(NX) * DX)
    np.testing.assert_array_equal(ds.y.values, np.arange(NY) * DX)
    np.testing.assert_array_equal(ds.time.values, np.array([100, 200, 300]) * 8e-4)
    assert ds.step.dtype == np.int64 and list(ds.step.values) == [100, 200, 300]
    assert "step" in ds.coords and "x_offset" in ds.coords
    np.testing.assert_array_equal(ds.x_offset.values, np.arange(3) * DX)
    for k in range(3):
        for name in SNAPSHOT_FIELDS:
            np.testing.assert_array_equal(ds[name].isel(time=k).values, _snap(k)[name].astype(dtype))
    lab = open_fields(p).x_lab
    assert lab.dims == ("time", "x")
    np.testing.assert_allclose(lab.values[2], np.arange(NX) * DX + 2 * DX)


def test_state_objects_and_step_order(tmp_path):
    from dynfrac.kernels.common import Grid, State

    s = State.zeros(Grid(NX, NY))
    s.step = 50
    w = FieldWriter(tmp_path / "f.zarr", (NY, NX), DX, np.float64)
    w.append(s, time=0.04)
    assert list(w.steps()) == [50]
    with pytest.raises(ValueError, match="step"):
        w.append(s, time=0.04)  # same step again
    with pytest.raises(ValueError, match="shape"):
        w.append({k: np.zeros((NY + 1, NX)) for k in SNAPSHOT_FIELDS}, time=1.0, step=60)


def test_truncate_after_and_continue(tmp_path):
    p = tmp_path / "fields.zarr"
    w = _write(p, [100, 200, 300, 400])
    assert w.truncate_after(250) == 2
    ds = _open(p)
    assert list(ds.step.values) == [100, 200] and ds.phi.shape == (2, NY, NX)
    w.append(_snap(7), time=0.5, step=300, x_offset=1.0)
    ds = _open(p)
    assert list(ds.step.values) == [100, 200, 300]
    np.testing.assert_array_equal(ds.ux.isel(time=2).values, _snap(7)["ux"].astype(np.float32))
    # reopening continues the same store
    w2 = FieldWriter(p, (NY, NX), DX, np.float32)
    assert w2.count == 3 and list(w2.steps()) == [100, 200, 300]
    assert w2.truncate_after(0) == 0 and _open(p).sizes["time"] == 0


def test_reopen_with_other_grid_or_dtype_is_refused(tmp_path):
    p = tmp_path / "fields.zarr"
    _write(p, [100])
    with pytest.raises(OutputError, match="new run directory"):
        FieldWriter(p, (NY, NX + 1), DX, np.float32)
    with pytest.raises(OutputError):
        FieldWriter(p, (NY, NX), DX, np.float64)
    with pytest.raises(OutputError, match="spacing"):
        FieldWriter(p, (NY, NX), 0.1, np.float32)


class Killed(BaseException):
    """Stands for SIGKILL: nothing after it runs."""


N_WRITES_PER_SNAPSHOT = len(SNAPSHOT_FIELDS) + 3  # 5 fields + time, step, x_offset


@pytest.mark.parametrize("kill_at", list(range(N_WRITES_PER_SNAPSHOT)) + ["commit", "consolidate"])
def test_killed_mid_snapshot_is_repaired(tmp_path, monkeypatch, kill_at):
    p = tmp_path / "fields.zarr"
    _write(p, [100, 200])
    w = FieldWriter(p, (NY, NX), DX, np.float32)

    if kill_at == "consolidate":
        monkeypatch.setattr(FieldWriter, "_consolidate", lambda self: (_ for _ in ()).throw(Killed()))
    elif kill_at == "commit":
        real_setitem = zarr.core.attributes.Attributes.__setitem__

        def kill_on_commit(self, key, value):
            if key == fields_mod._COUNT:
                raise Killed()
            return real_setitem(self, key, value)

        monkeypatch.setattr(zarr.core.attributes.Attributes, "__setitem__", kill_on_commit)
    else:
        real = zarr.Array.__setitem__
        calls = {"n": 0}

        def counting(self, sel, value):
            if calls["n"] == kill_at:
                raise Killed()
            calls["n"] += 1
            return real(self, sel, value)

        monkeypatch.setattr(zarr.Array, "__setitem__", counting)

    with pytest.raises(Killed):
        w.append(_snap(2), time=0.3, step=300, x_offset=0.4)
    monkeypatch.undo()

    # a reader in the meantime sees only complete snapshots
    ds = _open(p)
    n = ds.sizes["time"]
    assert n in (2, 3)
    assert all(ds[k].shape[0] == n for k in ("phi", "ux", "uy", "vx", "vy", "step", "x_offset"))
    assert not np.isnan(ds.phi.values).any()

    # resume: reopen, truncate to the checkpoint's step, continue
    w2 = FieldWriter(p, (NY, NX), DX, np.float32)
    w2.truncate_after(200)
    w2.append(_snap(5), time=0.3, step=300, x_offset=0.4)
    ds = _open(p)
    assert list(ds.step.values) == [100, 200, 300]
    assert all(ds[k].shape[0] == 3 for k in ("phi", "ux", "uy", "vx", "vy", "time", "x_offset"))
    for name in SNAPSHOT_FIELDS:
        np.testing.assert_array_equal(ds[name].isel(time=2).values, _snap(5)[name].astype(np.float32))
        np.testing.assert_array_equal(ds[name].isel(time=1).values, _snap(1)[name].astype(np.float32))
    assert not list(p.rglob("*.partial"))


def test_interrupted_creation_is_redone_but_foreign_stores_are_left_alone(tmp_path):
    p = tmp_path / "fields.zarr"
    g = zarr.open_group(str(p), mode="w", zarr_format=2)
    g.create_array("phi", shape=(0, NY, NX), chunks=(1, NY, NX), dtype=np.float32)  # killed here
    w = FieldWriter(p, (NY, NX), DX, np.float32)
    w.append(_snap(0), time=0.1, step=10)
    assert list(_open(p).step.values) == [10]

    q = tmp_path / "other.zarr"
    g = zarr.open_group(str(q), mode="w", zarr_format=2)
    g.create_array("temperature", shape=(3,), dtype=np.float64)
    with pytest.raises(OutputError, match="not a dynfrac field store"):
        FieldWriter(q, (NY, NX), DX, np.float32)
    assert "temperature" in zarr.open_group(str(q), mode="r")
