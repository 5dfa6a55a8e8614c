"""dynfrac export: NetCDF readable by xarray, VTK image data readable by VTK, values and metadata round-trip.

The run directory is synthetic (config.toml + fields.zarr written with FieldWriter, treadmill
shifts included), so the expected values are known exactly; no simulation runs.
"""
from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import xarray as xr

from dynfrac.io import FieldWriter, config_from_toml, config_hash, load_config, open_fields
from dynfrac.io.export import export_run, read_vti, to_dataset

OVERRIDES = ["grid.height=4.0", "grid.width=20.0", "grid.spacing=1.0", "loading.w_over_gamma0=1.16",
             "model.g_delta=0.001"]
OFFSETS = [0.0, 0.5, 1.5]


def make_run(path, overrides=OVERRIDES, offsets=OFFSETS):
    """A run directory with len(offsets) snapshots: φ a crack band growing to the right, smooth u and v."""
    cfg = load_config(None, overrides)
    path.mkdir(parents=True)
    (path / "config.toml").write_text(cfg.to_toml())
    ny, nx = cfg.grid.shape
    h = cfg.grid.spacing
    y = -0.5 * cfg.grid.height + h * np.arange(ny)
    x = h * np.arange(nx)
    X, Y = np.meshgrid(x, y)
    attrs = {"model": cfg.model_params().as_dict(), "config": cfg.to_toml(), "config_hash": config_hash(cfg),
             "fields_every": 1.0, "dynfrac_version": "test"}
    with FieldWriter(path / "fields.zarr", (ny, nx), h, np.float64, y0=y[0], attrs=attrs) as fw:
        for k, x0 in enumerate(offsets):
            phi = np.where((np.abs(Y) < 0.6) & (X + x0 < 2.0 + k), 0.0, 1.0)
            ux = 0.01 * np.sin(X + x0 + k) * np.cos(Y)
            uy = 0.02 * Y * (1.0 + 0.1 * k) + 0.001 * X
            fw.append({"phi": phi, "ux": ux, "uy": uy, "vx": 0.1 * ux + k, "vy": -uy}, time=1.0 * k, step=100 * k,
                      x_offset=x0)
    json.dump({"status": "finished", "model": cfg.model_params().as_dict()}, open(path / "summary.json", "w"))
    return cfg


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    p = tmp_path_factory.mktemp("export") / "run"
    return p, make_run(p)


def test_netcdf_is_readable_by_xarray_with_derived_fields_and_metadata(run):
    path, cfg = run
    out = export_run(path, "netcdf")
    assert out == path / "export" / "fields.nc"
    ds = xr.open_dataset(out)
    src = open_fields(path / "fields.zarr")
    assert ds["phi"].dims == ("time", "y", "x") and ds.sizes == {"time": 3, "y": 5, "x": 21}
    for a, b in (("phi", "phi"), ("u_x", "ux"), ("u_y", "uy"), ("v_x", "vx"), ("v_y", "vy")):
        assert np.array_equal(ds[a].values, src[b].values), a
    assert list(ds["time"].values) == [0.0, 1.0, 2.0] and list(ds["step"].values) == [0, 100, 200]
    # lab frame: each snapshot's treadmill shift is added to x
    x_lab = src["x"].values[None, :] + np.array(OFFSETS)[:, None]
    assert np.array_equal(ds["x_lab"].values, x_lab)
    assert np.allclose(ds["x_deformed"].values, x_lab[:, None, :] + src["ux"].values)
    assert np.allclose(ds["y_deformed"].values, src["y"].values[None, :, None] + src["uy"].values)
    from dynfrac.plots import node_strain_energy

    e1 = node_strain_energy(src["ux"].values[1], src["uy"].values[1], cfg.model_params(), cfg.grid.spacing)
    assert np.allclose(ds["e_strain"].values[1], e1) and np.isfinite(ds["e_strain"].values).all()
    assert ds["e_strain"].values.max() > 0
    # the model parameters, the configuration and its hash
    assert ds.attrs["config_hash"] == config_hash(cfg)
    assert config_hash(config_from_toml(ds.attrs["config"])) == config_hash(cfg)
    assert ds.attrs["model_Gamma0"] == pytest.approx(cfg.model_params().Gamma0)
    assert ds.attrs["model_g_delta"] == pytest.approx(0.001) and ds.attrs["model_energy"] == "neo-hookean"
    ds.close()


def test_vtk_series_is_readable_by_vtk_and_round_trips(run, tmp_path):
    path, _ = run
    ds = to_dataset(path)
    pvd = export_run(path, "vtk", tmp_path / "vtk")
    coll = ET.parse(pvd).getroot()
    assert coll.get("type") == "Collection"
    entries = coll.find("Collection").findall("DataSet")
    assert [float(e.get("timestep")) for e in entries] == [0.0, 1.0, 2.0]
    for k, e in enumerate(entries):
        f = pvd.parent / e.get("file")
        v = read_vti(f)  # our own parse: the arrays round-trip exactly
        assert v["shape"] == (5, 21) and v["spacing"] == [1.0, 1.0, 1.0]
        assert v["origin"] == pytest.approx([OFFSETS[k], -2.0, 0.0])
        assert np.array_equal(v["point"]["phi"], ds["phi"].values[k])
        assert np.array_equal(v["point"]["u"][..., 0], ds["u_x"].values[k])
        assert np.array_equal(v["point"]["v"][..., 1], ds["v_y"].values[k])
        assert np.array_equal(v["point"]["deformed"][..., 0], ds["x_deformed"].values[k])
        assert np.array_equal(v["point"]["e_strain"], ds["e_strain"].values[k])
        assert v["field"]["time"][0] == float(k) and v["field"]["step"][0] == 100 * k

    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    r = vtk.vtkXMLImageDataReader()
    r.SetFileName(str(pvd.parent / entries[2].get("file")))
    r.Update()
    img = r.GetOutput()
    assert img.GetDimensions() == (21, 5, 1)
    assert img.GetOrigin() == pytest.approx((OFFSETS[2], -2.0, 0.0)) and img.GetSpacing() == (1.0, 1.0, 1.0)
    pd = img.GetPointData()
    assert np.array_equal(vtk_to_numpy(pd.GetArray("phi")).reshape(5, 21), ds["phi"].values[2])
    u = vtk_to_numpy(pd.GetArray("u"))
    assert u.shape == (105, 3) and np.array_equal(u[:, 1].reshape(5, 21), ds["u_y"].values[2])
    assert vtk_to_numpy(img.GetFieldData().GetArray("time"))[0] == 2.0


def test_export_command(run, tmp_path, capsys):
    from dynfrac.cli import main

    path, _ = run
    out = tmp_path / "x.nc"
    assert main(["export", str(path), "--to", "netcdf", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out) and xr.open_dataset(out).sizes["time"] == 3
    assert main(["export", str(tmp_path), "--to", "vtk"]) == 2
    err = capsys.readouterr().err
    assert "not a dynfrac run directory" in err and len(err.strip().splitlines()) == 1
