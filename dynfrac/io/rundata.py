"""Reading a run directory back: its time series, its newest field data (checkpoint or fields.zarr snapshot).

Readers for measurements made after the run (``dynfrac.analysis.analyze_run``). None of them raises for
missing or broken optional data: an unreadable series is "no series" (``{}``), a broken store or
checkpoint is "no snapshot" (None).
"""
from __future__ import annotations

import numpy as np

from .checkpoint import CheckpointError, list_checkpoints, read_checkpoint
from .fields import open_fields
from .rundir import RunDirectory
from .timeseries import read_timeseries

__all__ = ["FIELD_NAMES", "run_timeseries", "last_checkpoint", "last_field_snapshot", "latest_snapshot",
           "value_at_step"]

#: the node arrays of a snapshot, as float64
FIELD_NAMES = ("phi", "ux", "uy", "vx", "vy")


def run_timeseries(rd: RunDirectory) -> dict:
    """The run's time series (``read_timeseries``); ``{}`` when it is missing, unreadable or has no step column."""
    if not rd.timeseries.is_file():
        return {}
    try:
        ts = read_timeseries(rd.timeseries)
    except Exception:  # noqa: BLE001 - an unreadable series is "no series"
        return {}
    return ts if ts and "step" in ts else {}


def last_checkpoint(rd: RunDirectory):
    """The newest readable checkpoint (unreadable ones are skipped) as a dict: kind 'checkpoint', step, x0,
    arrays, dissipated; None without one."""
    for step, path in reversed(list_checkpoints(rd.checkpoints)):
        try:
            state, _ = read_checkpoint(path)
        except CheckpointError:
            continue
        arrs = {k: np.asarray(getattr(state, k), dtype=np.float64) for k in FIELD_NAMES}
        return {"kind": "checkpoint", "step": int(state.step), "x0": float(state.extra.get("x0", 0.0)),
                "arrays": arrs, "dissipated": float(state.dissipated)}
    return None


def last_field_snapshot(rd: RunDirectory):
    """The last snapshot of fields.zarr as a dict: kind 'fields', step, x0, arrays, t; None without one."""
    if not rd.fields.exists():
        return None
    try:
        ds = open_fields(rd.fields)
        if ds.sizes.get("time", 0) == 0:
            return None
        last = ds.isel(time=-1)
        arrs = {k: np.asarray(last[k].values, dtype=np.float64) for k in FIELD_NAMES}
        return {"kind": "fields", "step": int(last["step"].values), "x0": float(last["x_offset"].values),
                "arrays": arrs, "t": float(last["time"].values)}
    except Exception:  # noqa: BLE001 - a broken store is "no snapshot"
        return None


def latest_snapshot(run_dir):
    """The newest field data of a run: a dict with kind ('checkpoint' | 'fields'), step, x0 and
    arrays (phi, ux, uy, vx, vy as float64), or None."""
    rd = RunDirectory(run_dir)
    ck = last_checkpoint(rd)
    fs = last_field_snapshot(rd)
    if ck is None:
        return fs
    if fs is None:
        return ck
    return fs if fs["step"] > ck["step"] else ck


def value_at_step(ts: dict, name: str, step: int) -> float:
    """Column ``name`` of the series at ``step``: that row's value (the last such row), else linearly
    interpolated between the finite rows around it; nan outside them or without the column."""
    if not ts or name not in ts or len(ts["step"]) == 0:
        return float("nan")
    st = np.asarray(ts["step"], dtype=float)
    val = np.asarray(ts[name], dtype=float)
    k = np.nonzero(st == step)[0]
    if k.size:
        return float(val[k[-1]])
    m = np.isfinite(val)
    if m.sum() < 2 or step < st[m][0] or step > st[m][-1]:
        return float("nan")
    return float(np.interp(step, st[m], val[m]))
