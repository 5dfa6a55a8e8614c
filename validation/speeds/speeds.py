"""Tip speeds against the wave speeds of the prestretched far field (issue 15, item 3).

    python validation/speeds/speeds.py RUN [RUN ...]

For each run: the run-time speed (trailing 1 ξ/c_s least-squares slope, timeseries.csv `v`) and the
analysis speed (centred Savitzky–Golay, 4 ξ/c_s, ``diagnostics.tip.speed_report``) against c_s and c_R of
the prestretched far field (``model.waves``, summary.json). Writes speeds.png and speeds.json here.
The window-length study: the smoothed v_max for windows 1, 2, 4, 8 ξ/c_s (the trailing slope's spikes are
the lattice stick–slip, not a speed).
"""
from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

import numpy as np

from dynfrac.diagnostics.tip import savgol_speed, speed_report
from dynfrac.io import read_timeseries

HERE = Path(__file__).resolve().parent


def measure(run: Path) -> dict:
    s = json.loads((run / "summary.json").read_text())
    cfg = tomllib.loads((run / "config.toml").read_text())
    ts = read_timeseries(run / "timeseries.csv")
    t, x, v_tr = (np.asarray(ts[k], float) for k in ("t", "x_tip", "v"))
    lim = {"c_R_prestretched": s.get("c_R_prestretched"), "c_s_prestretched": s.get("c_s_prestretched")}
    rep = speed_report(t, x, window=4.0, spacing=cfg.get("grid", {}).get("spacing", 0.2), transient=2.0,
                       limits=lim)
    windows = {w: float(np.nanmax(np.where(t > 2.0, savgol_speed(t, x, w), np.nan))) for w in (1.0, 2.0, 4.0, 8.0)}
    late = t > 2.0
    return {"run": run.name, "energy": cfg.get("model", {}).get("energy", "neo-hookean"),
            "w_over_gamma0": cfg.get("loading", {}).get("w_over_gamma0", 2.0),
            "height": cfg.get("grid", {}).get("height", 40.0), "dt": s["time_step"]["dt"],
            "timeseries_every": cfg.get("output", {}).get("timeseries_every", 100),
            "c_s_prestretched": lim["c_s_prestretched"], "c_R_prestretched": lim["c_R_prestretched"],
            "v_max_trailing": float(np.nanmax(v_tr[late])), "v_max_savgol_4": rep["v_max"],
            "v_end_savgol_4": rep["v_end"], "v_max_by_window": windows, "above": rep["above"],
            "warnings": rep["warnings"], "stick_slip": rep["stick_slip"],
            "_series": (t, x, v_tr, savgol_speed(t, x, 4.0), ts["d_over_H"])}


def figure(results, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 1, figsize=(8, 3.3 * len(results)), squeeze=False)
    for ax, r in zip(axes[:, 0], results):
        t, x, v_tr, v_sg, d = r["_series"]
        ax.plot(d, v_tr, color="0.65", lw=0.7, label="run-time: trailing 1 ξ/c_s slope")
        ax.plot(d, v_sg, "C0", lw=1.4, label="analysis: centred Savitzky–Golay, 4 ξ/c_s")
        if r["c_R_prestretched"]:
            ax.axhline(r["c_R_prestretched"], color="C3", ls="--", lw=1.0,
                       label=f"$c_R$ of the prestretched far field = {r['c_R_prestretched']:.4f} $c_s$")
        ax.axhline(r["c_s_prestretched"] or 1.0, color="k", ls=":", lw=1.0, label="$c_s$ (along x, prestretched)")
        ax.set(xlabel="d / H", ylabel="v / $c_s$", ylim=(0.6, 1.05),
               title=f"{r['run']}: {r['energy']}, W/Γ0 = {r['w_over_gamma0']:g}, H = {r['height']:g}ξ")
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv) -> int:
    res = [measure(Path(a)) for a in argv]
    figure(res, HERE / "speeds.png")
    clean = [{k: v for k, v in r.items() if k != "_series"} for r in res]
    (HERE / "speeds.json").write_text(json.dumps(clean, indent=1, default=float))
    for r in clean:
        print(r["run"], "c_R", r["c_R_prestretched"], "v_max trailing", round(r["v_max_trailing"], 4), "S-G",
              round(r["v_max_savgol_4"], 4), "by window", {k: round(v, 4) for k, v in r["v_max_by_window"].items()},
              r["warnings"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
