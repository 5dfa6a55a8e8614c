"""Draw φ < ½ (the broken material) of a run's newest snapshot (checkpoint or fields.zarr) in the lab frame:
the whole crack, true aspect, and a band around the crack line with y stretched.

Usage: python validation/oscillation/phi_snapshot.py RUN OUT.png [TITLE]
"""
from __future__ import annotations

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from dynfrac.io.rundata import latest_snapshot


def main(argv: list[str]) -> int:
    run, out = argv[0], argv[1]
    title = argv[2] if len(argv) > 2 else run
    s = latest_snapshot(run)
    phi = s["arrays"]["phi"]
    ny, nx = phi.shape
    h = 0.2
    x = np.arange(nx) * h + s["x0"]
    y = (np.arange(ny) - (ny - 1) / 2) * h
    broken = phi < 0.5
    cols = np.flatnonzero(broken.any(axis=0))
    fig, (a, b) = plt.subplots(2, 1, figsize=(11, 6.5), gridspec_kw={"height_ratios": [1.0, 1.3]})
    for ax, half, aspect in ((a, 0.5 * (ny - 1) * h, "equal"), (b, 12.0, "auto")):
        m = np.abs(y) <= half
        ax.contourf(x, y[m], phi[m], levels=[0.0, 0.5, 1.0], colors=["k", "w"])
        ax.set_aspect(aspect)
        ax.set_ylabel("y (ξ)")
        if cols.size:
            ax.set_xlim(x[max(cols[0] - 50, 0)], x[min(cols[-1] + 250, nx - 1)])
    a.set_title(f"{title}: φ < ½ (black) at step {s['step']} — true aspect, the whole strip height")
    b.set_title("the same, |y| ≤ 12ξ, y stretched")
    b.set_xlabel("x (ξ, lab frame)")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
