"""Field snapshots in a zarr store (``fields.zarr``) that ``xarray.open_zarr`` reads as (time, y, x).

Layout (Zarr format 2, written with zarr-python 3, consolidated metadata):

- ``phi, ux, uy, vx, vy`` (time, y, x), the chosen dtype, one chunk per snapshot;
- ``time`` (time) float64, ξ/c_s — the dimension coordinate;
- ``step`` (time) int64 and ``x_offset`` (time) float64, ξ — coordinates; the
  lab-frame abscissa of column i in snapshot k is ``x[i] + x_offset[k]`` (the
  treadmill shifts the frame; :func:`open_fields` adds it as ``x_lab``);
- ``x`` (x) = i·spacing and ``y`` (y) = y0 + j·spacing, ξ (node (j, i) of the grid,
  y measured from the bottom row);
- root attributes: ``spacing``, ``dynfrac_snapshots`` (the committed count) and, for a
  run's store, ``model`` (the model parameters, as summary.json's), ``config`` (the
  resolved configuration, TOML text), ``config_hash``, ``fields_every`` (the snapshot
  interval in ξ/c_s, "auto" resolved) and ``dynfrac_version``. The last snapshot of a
  finished, stopped or interrupted run is its final state (written at the end of the run
  even when off the ``fields_every`` schedule).

Crash safety. A snapshot is written as: grow every time array by one and
write its data (each chunk/metadata file is replaced atomically by zarr's
LocalStore), then record the snapshot count in the root attribute
``dynfrac_snapshots``, then re-consolidate the metadata. The consolidated
metadata — what ``xarray.open_zarr`` reads — therefore only ever describes
complete snapshots; after a kill, reopening with :class:`FieldWriter` (or
calling :meth:`FieldWriter.truncate_after`) cuts every array back to the
recorded count and re-consolidates.
"""
from __future__ import annotations

import contextlib
import warnings
from pathlib import Path

import numpy as np

from .atomic import OutputError, fault_point

__all__ = ["FieldWriter", "open_fields", "SNAPSHOT_FIELDS"]

SNAPSHOT_FIELDS = ("phi", "ux", "uy", "vx", "vy")
_TIME_1D = ("time", "step", "x_offset")
_COUNT = "dynfrac_snapshots"
_FORMAT = 1
_ATTRS = {
    "phi": {"long_name": "phase field φ (1 intact, 0 broken)", "units": "1"},
    "ux": {"long_name": "displacement u_x", "units": "xi"},
    "uy": {"long_name": "displacement u_y", "units": "xi"},
    "vx": {"long_name": "velocity v_x", "units": "c_s"},
    "vy": {"long_name": "velocity v_y", "units": "c_s"},
    "time": {"long_name": "time", "units": "xi/c_s"},
    "step": {"long_name": "time step index", "units": "1"},
    "x_offset": {"long_name": "lab-frame x of grid column 0 (treadmill shift)", "units": "xi"},
    "x": {"long_name": "x of grid column (co-moving frame)", "units": "xi"},
    "y": {"long_name": "y of grid row (y0 + j·spacing; 0 on the strip's centre line)", "units": "xi"},
}
_T_CHUNK = 4096
#: root attributes the run adds at creation (``FieldWriter(attrs=...)``): the model parameters, the
#: configuration (resolved TOML) and its hash, the snapshot interval, the code version
_META = ("model", "config", "config_hash", "fields_every", "dynfrac_version")


def _zarr():
    import zarr

    return zarr


class FieldWriter:
    """Append snapshots of φ, u, v to ``path`` (a zarr directory store).

    An existing store is reopened for appending (grid shape, spacing and dtype
    must match) and repaired if a previous writer was killed mid-snapshot.
    """

    def __init__(self, path: str | Path, grid_shape: tuple[int, int], spacing: float, dtype=np.float64,
                 y0: float = 0.0, attrs: dict | None = None):
        self.path = Path(path)
        self.attrs = dict(attrs or {})  # extra root attributes written at creation (JSON values)
        self.shape = (int(grid_shape[0]), int(grid_shape[1]))
        self.spacing = float(spacing)
        self.y0 = float(y0)  # y of row 0 (the strip puts y = 0 on its centre row)
        self.dtype = np.dtype(dtype)
        if self.dtype.kind != "f":
            raise ValueError(f"fields: dtype must be floating point, got {self.dtype}")
        try:
            if (self.path / ".zgroup").exists():
                self._open_existing()
            else:
                self._create()
        except OutputError:
            raise
        except OSError as e:
            raise OutputError(f"{self.path}: cannot open field store: {e.strerror or e}", e.errno) from e

    # ------------------------------------------------------------------ setup
    def _create(self) -> None:
        zarr = _zarr()
        ny, nx = self.shape
        g = zarr.open_group(str(self.path), mode="w", zarr_format=2)
        for name in SNAPSHOT_FIELDS:
            g.create_array(
                name, shape=(0, ny, nx), chunks=(1, ny, nx), dtype=self.dtype, fill_value=np.nan,
                attributes={"_ARRAY_DIMENSIONS": ["time", "y", "x"], "coordinates": "step x_offset", **_ATTRS[name]},
            )
        for name, dt, fill in (("time", np.float64, np.nan), ("step", np.int64, None), ("x_offset", np.float64, np.nan)):
            g.create_array(name, shape=(0,), chunks=(_T_CHUNK,), dtype=dt, fill_value=fill,
                           attributes={"_ARRAY_DIMENSIONS": ["time"], **_ATTRS[name]})
        for name, n in (("x", nx), ("y", ny)):
            a = g.create_array(name, shape=(n,), chunks=(n,), dtype=np.float64, fill_value=np.nan,
                               attributes={"_ARRAY_DIMENSIONS": [name], **_ATTRS[name]})
            a[:] = np.arange(n, dtype=np.float64) * self.spacing + (self.y0 if name == "y" else 0.0)
        g.attrs.update({**self.attrs, _COUNT: 0, "dynfrac_format": _FORMAT, "spacing": self.spacing,
                        "title": "dynfrac field snapshots"})
        self._group = g
        self._n = 0
        self._consolidate()

    def _open_existing(self) -> None:
        zarr = _zarr()
        try:
            g = zarr.open_group(str(self.path), mode="a", use_consolidated=False)
            if _COUNT not in g.attrs:
                ours = {*SNAPSHOT_FIELDS, *_TIME_1D, "x", "y"}
                if set(g.keys()) <= ours and not set(g.attrs) - {"dynfrac_format", "spacing", "title", *_META}:
                    # our own creation was interrupted: no snapshot was ever committed
                    self._create()
                    return
                raise OutputError(f"{self.path}: a zarr group that is not a dynfrac field store; not touching it")
            n = int(g.attrs[_COUNT])
            arrays = {k: g[k] for k in (*SNAPSHOT_FIELDS, *_TIME_1D)}
        except Exception as e:  # broken metadata: nothing we can safely append to
            raise OutputError(f"{self.path}: not a readable dynfrac field store ({type(e).__name__}: {e})") from e
        a = arrays["phi"]
        if tuple(a.shape[1:]) != self.shape or np.dtype(a.dtype) != self.dtype:
            raise OutputError(
                f"{self.path}: existing snapshots are {a.shape[1:]} {a.dtype}, "
                f"not {self.shape} {self.dtype}; use a new run directory"
            )
        if not np.isclose(float(g.attrs.get("spacing", np.nan)), self.spacing, rtol=1e-12, atol=0):
            raise OutputError(f"{self.path}: existing spacing {g.attrs.get('spacing')} differs from {self.spacing}")
        self._group = g
        self._n = n
        self._repair()

    def _arrays(self):
        return [self._group[k] for k in (*SNAPSHOT_FIELDS, *_TIME_1D)]

    def _repair(self) -> None:
        """Cut every time array back to the committed count; drop zarr's leftover temp files."""
        n = self._n
        for a in self._arrays():
            if a.shape[0] != n:
                a.resize((n, *a.shape[1:]))
        for p in self.path.rglob("*.partial"):
            with contextlib.suppress(OSError):
                p.unlink()
        self._consolidate()

    def _consolidate(self) -> None:
        zarr = _zarr()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            zarr.consolidate_metadata(str(self.path))

    # ------------------------------------------------------------------ API
    @property
    def count(self) -> int:
        """Number of complete snapshots."""
        return self._n

    def steps(self) -> np.ndarray:
        """Step of every complete snapshot."""
        return np.asarray(self._group["step"][: self._n]) if self._n else np.zeros(0, np.int64)

    def append(self, fields, time: float, step: int | None = None, x_offset: float = 0.0) -> int:
        """Write one snapshot; ``fields`` is a State (its ``step`` is used if ``step`` is None) or a
        mapping with phi, ux, uy, vx, vy. Steps must increase. Returns the snapshot index."""
        if step is None:
            step = getattr(fields, "step", None)
            if step is None:
                raise ValueError("fields.append: give step= (or pass a State)")
        step = int(step)
        get = fields.__getitem__ if isinstance(fields, dict) else (lambda k: getattr(fields, k))
        data = {}
        for k in SNAPSHOT_FIELDS:
            a = np.asarray(get(k))
            if a.shape != self.shape:
                raise ValueError(f"fields.append: {k} has shape {a.shape}, expected {self.shape}")
            data[k] = a.astype(self.dtype, copy=False)
        if self._n:
            last = int(self._group["step"][self._n - 1])
            if step <= last:
                raise ValueError(
                    f"fields.append: step {step} ≤ last snapshot's step {last} (call truncate_after on resume)"
                )
        n = self._n
        try:
            for k in SNAPSHOT_FIELDS:
                a = self._group[k]
                a.resize((n + 1, *self.shape))
                a[n] = data[k]
            for k, v in (("time", float(time)), ("step", step), ("x_offset", float(x_offset))):
                a = self._group[k]
                a.resize((n + 1,))
                a[n] = v
            fault_point("fields-commit", self.path)
            self._group.attrs[_COUNT] = n + 1  # the commit
            self._n = n + 1
            self._consolidate()
        except OSError as e:
            raise OutputError(f"{self.path}: cannot write snapshot at step {step}: {e.strerror or e}", e.errno) from e
        return n

    def truncate_after(self, step: int) -> int:
        """Drop snapshots with step > ``step`` and repair a half-written one; returns snapshots kept."""
        steps = self.steps()
        keep = int(np.searchsorted(steps, int(step), side="right"))
        if keep != self._n:
            self._group.attrs[_COUNT] = keep
            self._n = keep
        self._repair()
        return keep

    def close(self) -> None:
        """Nothing is buffered; kept for symmetry with the other writers."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def open_fields(path: str | Path):
    """``xarray.open_zarr(path)`` with the lab-frame abscissa ``x_lab = x + x_offset`` added."""
    import xarray as xr

    ds = xr.open_zarr(str(path))
    return ds.assign_coords(x_lab=ds["x_offset"] + ds["x"])
