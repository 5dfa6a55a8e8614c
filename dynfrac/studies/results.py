"""The results table of a sweep: one row per point, built from the run directories only
(``point_row``, ``collect_rows``), written as results.csv and results.zarr (``write_results``) and read
back (``read_results_csv``, ``open_results``).

Results table
=============
``results.csv`` columns: ``index``, ``point`` (directory name), the axis keys, the linked keys, then
``status`` (a run's status: finished, wall-clock-limit, interrupted, non-finite, runaway; or invalid,
error, pending), ``reason``, ``steps``, ``t``, ``v_max``, ``d_over_H``, ``state`` (straight, oscillatory,
tip-split, tip-split-after-oscillation), ``v_c`` (speed at the oscillation onset), ``v_split`` (speed
5 ξ before the split point, ``diagnostics.oscillation.SPLIT_LEAD``), ``wavelength`` (λ), ``amplitude`` (A), ``half_angle``
(split half-angle, degrees), ``gamma`` (Γ/μξ from the dissipation, Γ0 + χ⁻¹v∫(∂_xφ)²dV, at the analysed
snapshot), ``ell`` (ℓ/ξ), ``error``; the analysis columns come from ``summary["analysis"]`` (state;
path.v_c, path.v_split, path.wavelength, path.amplitude; split.half_angle; gamma.Gamma_diss_snapshot; ell). Missing
values are empty; floats are written in shortest round-trip form. The table depends only on the run
directories, so it is identical whichever executor ran the points; wall times live in timings.csv.

``results.zarr`` holds the same columns as variables: in grid mode over the dimensions named by the
axis keys (coordinates = axis values; linked keys are coordinates along their leader's dimension), in
zip mode over the dimension ``point`` with the axis keys as coordinates; ``index`` and ``run_dir`` (the
point's run directory relative to the sweep directory) are variables too.
"""
from __future__ import annotations

import csv
import io
import json
import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .spec import Point, SweepSpec

__all__ = [
    "RESULT_COLUMNS",
    "ANALYSIS_KEYS",
    "FAILED_STATUSES",
    "point_row",
    "collect_rows",
    "results_dataset",
    "write_results",
    "open_results",
    "read_results_csv",
]

#: Columns after the axis and linked keys, in order.
RESULT_COLUMNS = ["status", "reason", "steps", "t", "v_max", "d_over_H", "state", "v_c", "v_split", "wavelength",
                  "amplitude", "half_angle", "gamma", "ell", "error"]
#: Table columns taken from summary["analysis"] (``dynfrac.analysis.analyze_run``): dotted paths into
#: it, first match wins; then, as a fallback for other layouts, the bare names searched anywhere.
ANALYSIS_KEYS: dict[str, tuple[str, ...]] = {
    "state": ("state", "crack_state"),
    "v_c": ("path.v_c", "v_c"),
    "v_split": ("path.v_split", "v_split"),
    "wavelength": ("path.wavelength", "wavelength"),
    "amplitude": ("path.amplitude", "amplitude"),
    "half_angle": ("split.half_angle", "half_angle"),
    "gamma": ("gamma.Gamma_diss_snapshot", "Gamma_diss_snapshot"),
    "ell": ("ell", "nonlinear_length"),
}
_STRING_COLUMNS = {"status", "reason", "state", "error"}
#: statuses counted as a failed point (``dynfrac sweep`` then exits 3)
FAILED_STATUSES = frozenset({"invalid", "error", "non-finite", "runaway"})


def _find(d, names: tuple[str, ...]):
    """The first of ``names`` (dotted paths) found in ``d``; then the last components searched anywhere."""
    if not isinstance(d, Mapping):
        return None
    for n in names:
        cur = d
        for part in n.split("."):
            cur = cur.get(part) if isinstance(cur, Mapping) else None
        if cur is not None and not isinstance(cur, Mapping):
            return cur
    return _search(d, tuple(n.rsplit(".", 1)[-1] for n in names), 0)


def _search(d, names, depth):
    if not isinstance(d, Mapping) or depth > 4:
        return None
    for n in names:
        if n in d and d[n] is not None and not isinstance(d[n], Mapping):
            return d[n]
    for v in d.values():
        r = _search(v, names, depth + 1) if isinstance(v, Mapping) else None
        if r is not None:
            return r
    return None


def _num(v):
    if v is None or isinstance(v, bool):
        return None if v is None else float(v)
    if isinstance(v, (int, float)):
        return float(v)
    try:
        import numpy as np

        if isinstance(v, np.generic) and np.ndim(v) == 0:
            return float(v)
    except Exception:  # noqa: BLE001
        pass
    return None


def _read_json(p: Path):
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def point_row(spec: SweepSpec, point: Point, out_dir: Path, invalid: str | None = None,
              fallback: dict | None = None) -> dict:
    """The table row of ``point``, from its run directory (or ``fallback``, a record from the worker)."""
    pdir = Path(out_dir) / "points" / point.dirname
    row: dict[str, Any] = {"index": point.index, "point": point.dirname, **point.values}
    for c in RESULT_COLUMNS:
        row[c] = None
    if invalid is not None:
        row.update(status="invalid", error=invalid)
        return row
    err = pdir / "error.txt"
    if fallback is not None and fallback.get("status") == "error" and fallback.get("error") and not err.is_file():
        row.update(status="error", error=fallback["error"])
        return row
    if err.is_file():
        try:
            first = err.read_text(encoding="utf-8").strip().splitlines()
        except OSError:
            first = []
        row.update(status="error", error=first[0] if first else "error")
        return row
    summary = _read_json(pdir / "summary.json")
    pjson = _read_json(pdir / "point.json") or {}
    if summary is None and fallback is not None:
        summary = fallback.get("summary")
        pjson = {**pjson, **({"analysis": fallback["analysis"]} if fallback.get("analysis") is not None else {})}
    if not isinstance(summary, Mapping):
        row["status"] = "pending"
        return row
    row.update(status=summary.get("status"), reason=summary.get("reason"), steps=_num(summary.get("step")),
               t=_num(summary.get("t")), v_max=_num(summary.get("v_max")), d_over_H=_num(summary.get("d_over_H")))
    analysis = summary.get("analysis")
    if not isinstance(analysis, Mapping):
        analysis = pjson.get("analysis")
    if isinstance(analysis, Mapping):
        for col, names in ANALYSIS_KEYS.items():
            v = _find(analysis, names)
            if col == "state":
                row[col] = v if isinstance(v, str) else None
            else:
                row[col] = _num(v)
    if row["steps"] is not None:
        row["steps"] = int(row["steps"])
    return row


def collect_rows(spec: SweepSpec, out_dir: str | Path, invalid: Mapping[int, str] | None = None,
                 fallbacks: Mapping[int, dict] | None = None) -> list[dict]:
    """The results table (list of rows in index order) built from the run directories."""
    invalid = invalid or {}
    fallbacks = fallbacks or {}
    return [point_row(spec, p, Path(out_dir), invalid.get(p.index), fallbacks.get(p.index)) for p in spec.points()]


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _columns(spec: SweepSpec) -> list[str]:
    return ["index", "point", *spec.keys, *RESULT_COLUMNS]


def _csv_text(spec: SweepSpec, rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = _columns(spec)
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def read_results_csv(path: str | Path) -> list[dict]:
    """The rows of a results.csv as dicts of strings (empty string = missing)."""
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def results_dataset(spec: SweepSpec, rows: list[dict]):
    """The results as an xarray Dataset over the axes (grid) or the point dimension (zip)."""
    import numpy as np
    import xarray as xr

    points = spec.points()
    if spec.mode == "zip":
        dims = ("point",)
        coords = {"point": np.arange(len(points))}
        for a in spec.axes:
            coords[a.key] = ("point", _coord_array(a.values))
        for lk in spec.linked:
            coords[lk.key] = ("point", _coord_array(lk.values))
    else:
        dims = tuple(a.key for a in spec.axes)
        coords = {a.key: _coord_array(a.values) for a in spec.axes}
        for lk in spec.linked:
            coords[lk.key] = (lk.leader, _coord_array(lk.values))
    shape = spec.shape
    data_vars = {}
    for col in ["index", "run_dir", *RESULT_COLUMNS]:
        if col in _STRING_COLUMNS or col == "run_dir":
            arr = np.empty(shape, dtype=object)
            arr[...] = ""
        elif col == "index":
            arr = np.full(shape, -1, dtype=np.int64)
        else:
            arr = np.full(shape, np.nan)
        for p, r in zip(points, rows):
            v = f"points/{r['point']}" if col == "run_dir" else r.get(col)
            if v is None:
                continue
            arr[p.position] = v if arr.dtype == object else v
        data_vars[col] = (dims, arr)
    attrs = {"name": spec.name, "mode": spec.mode, "axes": json.dumps([a.key for a in spec.axes]),
             "linked": json.dumps({lk.key: lk.leader for lk in spec.linked}), "description": spec.description,
             "plot": spec.plot or ""}
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def _coord_array(values):
    import numpy as np

    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        if all(isinstance(v, int) for v in values):
            return np.array(values, dtype=np.int64)
        return np.array(values, dtype=np.float64)
    arr = np.empty(len(values), dtype=object)
    arr[:] = [str(v) for v in values]
    return arr


def write_results(spec: SweepSpec, out_dir: str | Path, rows: list[dict], zarr: bool = True) -> None:
    """Write results.csv (atomically) and results.zarr (into a temporary directory, then renamed)."""
    from dynfrac.io import atomic_write_text

    out = Path(out_dir)
    atomic_write_text(out / "results.csv", _csv_text(spec, rows))
    if not zarr:
        return
    ds = results_dataset(spec, rows)
    tmp = out / f".results.zarr.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds.to_zarr(tmp, mode="w", consolidated=False)
    final = out / "results.zarr"
    old = out / f".results.zarr.old-{os.getpid()}"
    if final.exists():
        os.replace(final, old)
    os.replace(tmp, final)
    shutil.rmtree(old, ignore_errors=True)


def open_results(out_dir: str | Path):
    """The results Dataset of a sweep directory (loaded into memory); ``attrs["out_dir"]`` is set."""
    import warnings

    import xarray as xr

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = xr.open_zarr(Path(out_dir) / "results.zarr", consolidated=False).load()
    ds.attrs["out_dir"] = str(out_dir)
    return ds
