"""Redraw each reproduction sweep's study figure from its recorded table (<name>.csv + <name>.toml).

    python validation/reproductions/replot.py [NAME ...]      # default: every <name>.csv here

The sweep directories themselves are not kept between machines; the CSV holds every point's measurements,
so the figure (dynfrac.studies.figures.plot_study) is rebuilt from it: <name>.png.
"""
from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from dynfrac.studies.figures import plot_study

HERE = Path(__file__).resolve().parent


def dataset(name: str) -> xr.Dataset:
    spec = tomllib.loads((HERE / f"{name}.toml").read_text())
    df = pd.read_csv(HERE / f"{name}.csv")
    ds = xr.Dataset.from_dataframe(df.set_index("point"))
    axes = list(spec.get("axes", {}))
    ds.attrs.update({"name": spec["sweep"]["name"], "plot": spec["sweep"].get("plot", "phase-diagram"),
                     "axes": json.dumps(axes), "linked": json.dumps(spec.get("linked", {}))})
    return ds


def main(names) -> int:
    names = names or sorted(p.stem for p in HERE.glob("*.csv"))
    for n in names:
        print(plot_study(dataset(n), HERE / f"{n}.png"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
