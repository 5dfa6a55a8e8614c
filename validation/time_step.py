"""Accuracy study of the time step (issue 11): each case at the paper's Δt = 8·10⁻⁴ (one φ step) and at
the new default (time.dt = "auto", φ sub-steps "auto"), compared on the tip history.

Usage (runs are reused when their directory holds a finished run):
    .venv/bin/python validation/time_step.py --runs /tmp/ts [--cases default,kkl_H60_W3,...] [--run]

Per case it reports: max |Δx_tip| and max |Δy_tip| over the common time range (lab frame, the new run
interpolated onto the baseline's rows), the largest difference of the speed measured as the
least-squares slope of x_tip(t) over a centred 4 ξ/c_s window (t > 5 ξ/c_s), and — for a tip-split
— the fork position and branch half-angle from ``dynfrac analyze``. Criteria (issue 11): tip within
0.25ξ, speed within 0.01 c_s, fork within 2ξ, half-angle within 1°.
Writes validation/time_step.json and validation/time_step.png.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: name → (config file or None for the embedded default, extra overrides)
CASES = {
    "default": (None, []),
    "kkl_H60_W3": (HERE / "time_step" / "kkl_H60_W3.toml", []),
    "ell0_H60_W2": (HERE / "time_step" / "ell0_H60_W2.toml", []),
    "beta2.8": (None, ["model.beta=2.8"]),
}
BASE = ["time.dt=8e-4", "time.phi_substeps=1"]
WINDOW = 4.0  # ξ/c_s, the speed window of the criteria
TITLES = {"default": "default strip: KKL neo-Hookean\nH = 40ξ, $\\mathcal{W}/\\Gamma_0$ = 2, β = 0.28",
          "kkl_H60_W3": "KKL neo-Hookean, H = 60ξ\n$\\mathcal{W}/\\Gamma_0$ = 3 (tip-splits)",
          "ell0_H60_W2": "ℓ = 0 modified, g_δ = 10⁻³\nH = 60ξ, $\\mathcal{W}/\\Gamma_0$ = 2 (tip-splits)",
          "beta2.8": "default strip at β = 2.8\n(v ≈ 0.4–0.8 c_s)"}
CRITERIA = {"dx_tip": 0.25, "dv": 0.01, "dfork": 2.0, "dangle": 1.0}


def run_dirs(runs: Path, name: str) -> tuple[Path, Path]:
    return runs / f"{name}_dt8e-4", runs / f"{name}_auto"


def ensure_run(out: Path, cfg: Path | None, overrides: list[str]) -> None:
    summ = out / "summary.json"
    if summ.is_file() and json.loads(summ.read_text()).get("status") == "finished":
        return
    cmd = [sys.executable, "-m", "dynfrac.cli", "run"] + ([str(cfg)] if cfg else []) + ["--out", str(out), "--quiet"]
    for o in overrides + ["run.threads=1"]:
        cmd += ["--set", o]
    subprocess.run(cmd, check=True, cwd=ROOT)


def speed(t: np.ndarray, x: np.ndarray, window: float = WINDOW) -> np.ndarray:
    """Least-squares slope of x(t) over the centred window [t − w/2, t + w/2] (NaN where it is not full)."""
    v = np.full_like(t, np.nan)
    lo = np.searchsorted(t, t - 0.5 * window)
    hi = np.searchsorted(t, t + 0.5 * window, side="right")
    for k in range(t.size):
        if t[k] - 0.5 * window < t[0] or t[k] + 0.5 * window > t[-1]:
            continue
        tt, xx = t[lo[k]:hi[k]], x[lo[k]:hi[k]]
        if tt.size >= 3:
            v[k] = np.polyfit(tt - tt.mean(), xx, 1)[0]
    return v


def load(run: Path) -> dict:
    from dynfrac.io import read_timeseries

    ts = read_timeseries(run / "timeseries.csv")
    summ = json.loads((run / "summary.json").read_text())
    return {"t": np.asarray(ts["t"], float), "x": np.asarray(ts["x_tip"], float), "y": np.asarray(ts["y_tip"], float),
            "summary": summ}


def split_of(run: Path) -> dict | None:
    from dynfrac.analysis import analyze_run

    an = analyze_run(run, figures=False)["analysis"]
    sp = an.get("split") or {}
    st = an.get("state_quantities") or {}
    return {"state": an.get("state"), "split_x": sp.get("split_x"), "half_angle": sp.get("half_angle"),
            "state_quantities": st}


def compare(base: Path, new: Path) -> dict:
    """Differences new − baseline at the new run's rows (the baseline, sampled 8.4–18× more finely in time,
    interpolated onto them: interpolating the coarse run instead would measure its sampling, not its error)."""
    a, b = load(base), load(new)
    t_end = min(a["t"][-1], b["t"][-1])
    m = (b["t"] <= t_end) & (b["t"] >= a["t"][0])
    tb = b["t"][m]
    xa = np.interp(tb, a["t"], a["x"])
    ya = np.interp(tb, a["t"], a["y"])
    dx, dy = b["x"][m] - xa, b["y"][m] - ya
    va, vb = speed(a["t"], a["x"]), speed(b["t"], b["x"])
    va_on_b = np.interp(b["t"], a["t"], va)
    mv = m & (b["t"] > 5.0) & np.isfinite(vb) & np.isfinite(va_on_b) & (b["t"] < t_end - 0.5 * WINDOW)
    sa, sb = split_of(base), split_of(new)
    out = {
        "t_common": float(t_end), "travel": float(b["x"][m][-1] - b["x"][m][0]),
        "dx_tip": float(np.max(np.abs(dx))), "dy_tip": float(np.max(np.abs(dy))),
        "dx_tip_after_5": float(np.max(np.abs(dx[tb > 5.0]))),
        "dv": float(np.max(np.abs(vb[mv] - va_on_b[mv]))) if mv.any() else None,
        "v_end": [float(va_on_b[mv][-1]), float(vb[mv][-1])] if mv.any() else None,
        "steps": [a["summary"]["step"], b["summary"]["step"]],
        "dt": [a["summary"]["time_step"]["dt"] if "time_step" in a["summary"] else 8e-4,
               b["summary"]["time_step"]["dt"]],
        "phi_substeps": [1, b["summary"]["time_step"]["phi_substeps"]],
        "wall_s": [a["summary"].get("wall_seconds_total"), b["summary"].get("wall_seconds_total")],
        "state": [sa["state"], sb["state"]],
    }
    if sa["split_x"] is not None and sb["split_x"] is not None:
        out["fork_x"] = [sa["split_x"], sb["split_x"]]
        out["dfork"] = abs(sa["split_x"] - sb["split_x"])
        pre = xa < sa["split_x"] - 2.0  # y_tip of "the" tip is a branch choice after the fork
        out["dy_tip"] = float(np.max(np.abs(dy[pre])))
        out["dy_tip_note"] = "before the fork (x_tip < fork − 2ξ)"
    if sa["half_angle"] is not None and sb["half_angle"] is not None:
        out["half_angle"] = [sa["half_angle"], sb["half_angle"]]
        out["dangle"] = abs(sa["half_angle"] - sb["half_angle"])
    out["pass"] = all(out.get(k) is None or out[k] <= lim for k, lim in CRITERIA.items())
    out["_series"] = (a, b, va, vb)
    return out


def figure(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(results)
    fig, axes = plt.subplots(2, n, figsize=(3.6 * n, 5.4), squeeze=False)
    for k, (name, r) in enumerate(results.items()):
        a, b, va, vb = r["_series"]
        ax = axes[0, k]
        if "fork_x" in r:
            ax.axvline(np.interp(r["fork_x"][0], a["x"], a["t"]), color="0.5", ls=":", lw=1.0)
        ax.plot(a["t"], va, "k-", lw=1.4, label=f"Δt = 8·10⁻⁴ ({r['steps'][0]:,} steps)")
        ax.plot(b["t"], vb, "C3--", lw=1.2, label=f"Δt = {r['dt'][1]:.3g}, {r['phi_substeps'][1]} φ sub-steps "
                f"({r['steps'][1]:,})")
        ax.set_title(TITLES.get(name, name), fontsize=9)
        ax.set_xlabel("t  (ξ/c_s)")
        ax.set_ylabel("v / c_s  (4 ξ/c_s window)")
        ax.legend(fontsize=7, loc="lower right")
        ax = axes[1, k]
        t_end = r["t_common"]
        m = b["t"] <= t_end
        tb = b["t"][m]
        ax.plot(tb, b["x"][m] - np.interp(tb, a["t"], a["x"]), "C0-", lw=1.0, label="Δx_tip")
        dyp = b["y"][m] - np.interp(tb, a["t"], a["y"])
        if "fork_x" in r:  # after the fork "the" tip is a choice of branch: drawn up to 2ξ before it
            dyp = np.where(np.interp(tb, a["t"], a["x"]) < r["fork_x"][0] - 2.0, dyp, np.nan)
        ax.plot(tb, dyp, "C2-", lw=1.0, label="Δy_tip")
        ax.axhspan(-CRITERIA["dx_tip"], CRITERIA["dx_tip"], color="0.85", zorder=0, label="±0.25 ξ")
        ax.set_xlabel("t  (ξ/c_s)")
        ax.set_ylabel("new − baseline  (ξ)")
        if "fork_x" in r:
            ax.axvline(np.interp(r["fork_x"][0], a["x"], a["t"]), color="0.5", ls=":", lw=1.0, label="fork")
        ax.legend(fontsize=7, loc="lower left")
    fig.suptitle("Time-step accuracy: new default against the paper's Δt = 8·10⁻⁴", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=Path("/tmp/ts"))
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--run", action="store_true", help="run missing cases (one at a time, 1 thread each)")
    a = ap.parse_args(argv)
    results = {}
    for name in a.cases.split(","):
        cfg, extra = CASES[name]
        base, new = run_dirs(a.runs, name)
        if a.run:
            ensure_run(base, cfg, extra + BASE)
            ensure_run(new, cfg, extra)
        if not ((base / "summary.json").is_file() and (new / "summary.json").is_file()):
            print(f"{name}: runs missing in {a.runs}; skipped")
            continue
        results[name] = compare(base, new)
        r = {k: v for k, v in results[name].items() if k != "_series"}
        print(name, json.dumps(r))
    if not results:
        return 1
    figure(results, HERE / "time_step.png")
    clean = {k: {kk: vv for kk, vv in v.items() if kk != "_series"} for k, v in results.items()}
    (HERE / "time_step.json").write_text(json.dumps({"criteria": CRITERIA, "window": WINDOW, "cases": clean},
                                                    indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
