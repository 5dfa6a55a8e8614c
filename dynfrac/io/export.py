"""Export a run's field snapshots for other tools: NetCDF (xarray) or VTK image data (ParaView).

``dynfrac export RUN --to netcdf|vtk [--out PATH]``

Both hold, per snapshot of ``fields.zarr``: φ, u_x, u_y, v_x, v_y, the derived strain energy
density e_strain/μ (node average of the element energies, as the figures draw it; NaN-free) and
the deformed coordinates x + u_x, y + u_y, all in the lab frame (the treadmill's shift of each
snapshot added to x).

NetCDF (``RUN/export/fields.nc``): dims (time, y, x), written with xarray's h5netcdf engine
(NetCDF4) when installed, else scipy's (NetCDF3, 64-bit offsets). Coordinates ``time`` (ξ/c_s),
``step``, ``x_offset`` (time), ``x`` (x, co-moving frame), ``y`` (y) and ``x_lab`` (time, x) =
x + x_offset. Variables ``phi, u_x, u_y, v_x, v_y, e_strain, x_deformed, y_deformed``. Global
attributes: ``config`` (the resolved configuration, TOML text), ``config_hash``,
``model_<name>`` for every model parameter (summary.json's ``model``), ``spacing``, ``dynfrac_version``.

VTK (``RUN/export/vtk/``): one ImageData file ``fields_NNNN.vti`` per snapshot (origin =
(x_offset, y0, 0), spacing Δ, point data φ, u (3-vector), v (3-vector), e_strain, and
``deformed`` (x + u_x, y + u_y, 0), so ParaView's "Warp By Vector" with u gives the deformed
frame), and ``fields.pvd``, the time series that ParaView opens. Arrays are base64 binary
(appended to nothing: inline, little-endian, UInt64 headers).
"""
from __future__ import annotations

import base64
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

__all__ = ["export_run", "to_dataset", "write_netcdf", "write_vtk", "read_vti", "netcdf_engine"]

_RENAME = {"ux": "u_x", "uy": "u_y", "vx": "v_x", "vy": "v_y"}
_LONG = {
    "e_strain": ("strain energy density e_strain/μ (node average of the element energies)", "mu"),
    "x_deformed": ("deformed x: x_lab + u_x", "xi"),
    "y_deformed": ("deformed y: y + u_y", "xi"),
    "x_lab": ("lab-frame x of grid column (x + x_offset)", "xi"),
}


def netcdf_engine() -> str:
    """'h5netcdf' (NetCDF4) when importable, else 'scipy' (NetCDF3)."""
    try:
        import h5netcdf  # noqa: F401

        return "h5netcdf"
    except ImportError:
        return "scipy"


def _run_meta(run_dir: Path, ds) -> tuple[object, dict]:
    """(Config, model-parameter dict) of a run: fields.zarr's attributes, else config.toml / summary.json."""
    from ..config import config_from_toml, load_config

    text = ds.attrs.get("config")
    cfg = config_from_toml(text, source="fields.zarr") if text else load_config(run_dir / "config.toml")
    model = ds.attrs.get("model")
    if not model:
        try:
            model = json.loads((run_dir / "summary.json").read_text()).get("model")
        except (OSError, ValueError):
            model = None
    return cfg, (model or cfg.model_params().as_dict())


def to_dataset(run_dir: str | Path):
    """The run's snapshots with the derived fields and the lab-frame coordinates, as an xarray.Dataset."""
    import xarray as xr

    from ..plots import node_strain_energy
    from ..config import config_hash
    from .fields import open_fields

    run_dir = Path(run_dir)
    src = open_fields(run_dir / "fields.zarr")
    if src.sizes.get("time", 0) == 0:
        raise ValueError(f"{run_dir / 'fields.zarr'}: no snapshots to export")
    cfg, model = _run_meta(run_dir, src)
    params = cfg.model_params()
    spacing = float(src.attrs.get("spacing", cfg.grid.spacing))
    ds = src[["phi", "ux", "uy", "vx", "vy"]].rename(_RENAME).load()
    ds = ds.drop_vars([c for c in ("x_lab",) if c in ds.coords])
    ux = ds["u_x"].values.astype(np.float64)
    uy = ds["u_y"].values.astype(np.float64)
    e = np.stack([node_strain_energy(ux[k], uy[k], params, spacing) for k in range(ux.shape[0])])
    x_lab = ds["x"].values[None, :] + ds["x_offset"].values[:, None]
    dims = ("time", "y", "x")
    ds["e_strain"] = (dims, e.astype(ds["phi"].dtype, copy=False))
    ds["x_deformed"] = (dims, x_lab[:, None, :] + ux)
    ds["y_deformed"] = (dims, ds["y"].values[None, :, None] + uy)
    ds = ds.assign_coords(x_lab=(("time", "x"), x_lab))
    for name, (long, units) in _LONG.items():
        ds[name].attrs.update(long_name=long, units=units)
    for old, new in _RENAME.items():
        ds[new].attrs.update(src[old].attrs)
        ds[new].attrs.pop("coordinates", None)
    ds.attrs = {"title": "dynfrac field snapshots", "source": str(run_dir), "spacing": spacing,
                "config": src.attrs.get("config") or cfg.to_toml(),
                "config_hash": src.attrs.get("config_hash") or config_hash(cfg),
                "dynfrac_version": str(src.attrs.get("dynfrac_version", "")),
                **{f"model_{k}": v for k, v in model.items() if v is not None}}
    return ds


def write_netcdf(ds, out: str | Path, engine: str | None = None) -> Path:
    """``ds`` (from :func:`to_dataset`) to a NetCDF file; NetCDF3 gets int32 steps and string attributes."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    engine = engine or netcdf_engine()
    ds = ds.copy()
    if engine == "scipy":  # NetCDF3: no int64, attributes are numbers or text
        ds = ds.assign_coords(step=ds["step"].astype(np.int32))
        ds.attrs = {k: (v if isinstance(v, (int, float, str)) and not isinstance(v, bool) else str(v))
                    for k, v in ds.attrs.items()}
    tmp = out.with_name(f".{out.name}.tmp")
    ds.to_netcdf(tmp, engine=engine)
    tmp.replace(out)
    return out


# --------------------------------------------------------------------------- VTK
_VTK_TYPES = {np.dtype(np.float32): "Float32", np.dtype(np.float64): "Float64", np.dtype(np.int32): "Int32",
              np.dtype(np.int64): "Int64"}


def _b64(a: np.ndarray) -> str:
    """VTK inline binary: base64 of (UInt64 byte count, little-endian data)."""
    raw = np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
    return base64.b64encode(np.uint64(len(raw)).tobytes() + raw).decode("ascii")


def _point_data(ds_k) -> dict[str, np.ndarray]:
    """Point arrays of one snapshot in VTK order (x fastest): scalars (n,) and 3-vectors (n, 3)."""
    def flat(name):
        return np.asarray(ds_k[name].values).reshape(-1)

    zeros = np.zeros_like(flat("u_x"))
    return {"phi": flat("phi"), "e_strain": flat("e_strain"),
            "u": np.stack([flat("u_x"), flat("u_y"), zeros], axis=1),
            "v": np.stack([flat("v_x"), flat("v_y"), zeros], axis=1),
            "deformed": np.stack([flat("x_deformed"), flat("y_deformed"), zeros], axis=1)}


def _vti(ds_k, spacing: float) -> bytes:
    ny, nx = ds_k["phi"].shape
    origin = (float(ds_k["x_lab"].values[0]), float(ds_k["y"].values[0]), 0.0)
    root = ET.Element("VTKFile", type="ImageData", version="1.0", byte_order="LittleEndian",
                      header_type="UInt64")
    extent = f"0 {nx - 1} 0 {ny - 1} 0 0"
    img = ET.SubElement(root, "ImageData", WholeExtent=extent, Origin=" ".join(repr(o) for o in origin),
                        Spacing=f"{spacing!r} {spacing!r} {spacing!r}")
    fd = ET.SubElement(img, "FieldData")
    for name, val in (("time", float(ds_k["time"])), ("step", int(ds_k["step"]))):
        arr = np.array([val], dtype=np.float64 if name == "time" else np.int64)
        da = ET.SubElement(fd, "DataArray", type=_VTK_TYPES[arr.dtype], Name=name, NumberOfTuples="1",
                           format="binary")
        da.text = _b64(arr)
    piece = ET.SubElement(img, "Piece", Extent=extent)
    pd = ET.SubElement(piece, "PointData", Scalars="phi", Vectors="u")
    for name, a in _point_data(ds_k).items():
        attrs = {"type": _VTK_TYPES[a.dtype], "Name": name, "format": "binary"}
        if a.ndim == 2:
            attrs["NumberOfComponents"] = str(a.shape[1])
        da = ET.SubElement(pd, "DataArray", **attrs)
        da.text = _b64(a)
    ET.SubElement(piece, "CellData")
    return b'<?xml version="1.0"?>\n' + ET.tostring(root, encoding="utf-8")


def write_vtk(ds, out_dir: str | Path) -> Path:
    """One ``fields_NNNN.vti`` per snapshot and the ``fields.pvd`` series in ``out_dir``; returns the .pvd."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    spacing = float(ds.attrs["spacing"])
    coll = ET.Element("VTKFile", type="Collection", version="1.0", byte_order="LittleEndian")
    c = ET.SubElement(coll, "Collection")
    for k in range(ds.sizes["time"]):
        s = ds.isel(time=k)
        name = f"fields_{k:04d}.vti"
        (out_dir / name).write_bytes(_vti(s, spacing))
        ET.SubElement(c, "DataSet", timestep=repr(float(s["time"])), group="", part="0", file=name)
    for stale in sorted(out_dir.glob("fields_*.vti"))[ds.sizes["time"]:]:  # from a longer earlier export
        stale.unlink()
    pvd = out_dir / "fields.pvd"
    pvd.write_bytes(b'<?xml version="1.0"?>\n' + ET.tostring(coll, encoding="utf-8"))
    return pvd


def read_vti(path: str | Path) -> dict:
    """Parse a .vti written by :func:`write_vtk` (no VTK needed): origin, spacing, extent, field and
    point arrays (point arrays reshaped to (ny, nx) or (ny, nx, 3))."""
    root = ET.parse(path).getroot()
    img = root.find("ImageData")
    ext = [int(v) for v in img.get("WholeExtent").split()]
    nx, ny = ext[1] - ext[0] + 1, ext[3] - ext[2] + 1
    rev = {v: k for k, v in _VTK_TYPES.items()}

    def decode(da):
        raw = base64.b64decode(da.text)
        n = int(np.frombuffer(raw[:8], "<u8")[0])
        return np.frombuffer(raw[8:8 + n], rev[da.get("type")].newbyteorder("<"))

    out = {"origin": [float(v) for v in img.get("Origin").split()],
           "spacing": [float(v) for v in img.get("Spacing").split()], "shape": (ny, nx),
           "field": {da.get("Name"): decode(da) for da in img.find("FieldData")}, "point": {}}
    for da in img.find("Piece").find("PointData"):
        a = decode(da)
        comp = int(da.get("NumberOfComponents", "1"))
        out["point"][da.get("Name")] = a.reshape(ny, nx, comp) if comp > 1 else a.reshape(ny, nx)
    return out


def export_run(run_dir: str | Path, to: str, out: str | Path | None = None) -> Path:
    """Export ``run_dir``'s snapshots ``to`` 'netcdf' (a file) or 'vtk' (a directory with a .pvd); returns
    the file written (the .pvd for VTK). ``out`` default: RUN/export/fields.nc or RUN/export/vtk/."""
    run_dir = Path(run_dir)
    ds = to_dataset(run_dir)
    if to == "netcdf":
        return write_netcdf(ds, Path(out) if out else run_dir / "export" / "fields.nc")
    if to == "vtk":
        return write_vtk(ds, Path(out) if out else run_dir / "export" / "vtk")
    raise ValueError(f"export: unknown format {to!r} (netcdf or vtk)")
