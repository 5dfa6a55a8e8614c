"""Parameter studies: sweeps of dynfrac runs over a grid (or zip) of configuration values.

sweep      -- the sweep file format (TOML), its validation, ``run_sweep`` and the results table
executors  -- where the points run: local processes, a Dask cluster, or in this process
presets    -- the paper's studies (Figs. 4a, 5a, 5d, 7a/b, 8a) at "cpu" and "paper" size, with their figures
cli        -- ``dynfrac sweep`` (``run_sweep_command``)

Quick start::

    from dynfrac.studies import run_sweep, open_results
    res = run_sweep("load-scan.toml", "sweeps/load-scan", workers=2)
    ds = open_results("sweeps/load-scan")     # xarray Dataset over the sweep's axes
"""
from .sweep import (
    Axis,
    Linked,
    Point,
    SweepError,
    SweepResult,
    SweepSpec,
    load_sweep,
    open_results,
    read_results_csv,
    run_sweep,
    sweep_from_dict,
)

__all__ = [
    "Axis",
    "Linked",
    "Point",
    "SweepError",
    "SweepResult",
    "SweepSpec",
    "load_sweep",
    "open_results",
    "read_results_csv",
    "run_sweep",
    "sweep_from_dict",
]
