"""Parameter studies: sweeps of dynfrac runs over a grid (or zip) of configuration values.

spec       -- the sweep file format (TOML): its spec types, parser and validation, each point's configuration
results    -- the results table: rows from the run directories, results.csv and results.zarr
sweep      -- ``run_sweep``: the sweep directory, continuing a sweep, timings
executors  -- where the points run: local processes, a Dask cluster, or in this process
presets    -- the paper's studies (Figs. 4a, 5a, 5d, 7a/b, 8a) as sweeps at "cpu" and "paper" size
figures    -- the studies' figures, drawn from the results Dataset
cli        -- ``dynfrac sweep`` (``run_sweep_command``)

Quick start::

    from dynfrac.studies import run_sweep, open_results
    res = run_sweep("load-scan.toml", "sweeps/load-scan", workers=2)
    ds = open_results("sweeps/load-scan")     # xarray Dataset over the sweep's axes
"""
from .results import open_results, read_results_csv
from .spec import Axis, Linked, Point, SweepError, SweepSpec, load_sweep, sweep_from_dict
from .sweep import SweepResult, run_sweep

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
