"""Validation of the main job (issue 3): the default strip's acceleration, convergence in dt and g_δ,
and a 𝒲/Γ0 scan.

    python validation/strip/run_strip_validation.py [--only NAME ...] [--out validation/strip/runs]

Each case is a `dynfrac run` of the default configuration with a few overrides; results (v/c_s against
d/H) go to validation/strip/*.png and validation/strip/results.json, summarised in
validation/strip/README.md by hand from those numbers.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from dynfrac.io import load_config, read_timeseries
from dynfrac.simulation import Simulation

HERE = Path(__file__).parent
C_R = 0.9325

H20 = ["grid.height=20.0", "grid.width=40.0", "damping.left_width=6.0"]
CASES = {
    # convergence in dt and g_δ at H = 20, W = 40, 𝒲/Γ0 = 2
    "H20-dt8e-4": H20,
    "H20-dt4e-4": H20 + ["time.dt=4e-4"],
    "H20-gdelta3e-3": H20 + ["model.g_delta=3e-3"],
    "H20-gdelta1e-2": H20 + ["model.g_delta=1e-2"],
    # 𝒲/Γ0 scan at H = 20, W = 40
    "H20-W1.5": ["grid.height=20.0", "grid.width=40.0", "loading.w_over_gamma0=1.5", "damping.left_width=6.0"],
    "H20-W2.0": ["grid.height=20.0", "grid.width=40.0", "loading.w_over_gamma0=2.0", "damping.left_width=6.0"],
    "H20-W2.5": ["grid.height=20.0", "grid.width=40.0", "loading.w_over_gamma0=2.5", "damping.left_width=6.0"],
    "H20-W3.0": ["grid.height=20.0", "grid.width=40.0", "loading.w_over_gamma0=3.0", "damping.left_width=6.0"],
    # the embedded default: H = 40, W = 80, 𝒲/Γ0 = 2, dt = 8e-4, g_δ = 1e-3 (run to d/H = 1)
    "default": ["run.max_distance=1.0"],
}
COMMON = ["run.max_distance=1.5", "run.progress=false", "output.fields_every=50.0"]


def smooth(t, x, window):
    """Tip speed with a longer least-squares window (ξ/c_s), to average out lattice stick-slip."""
    from dynfrac.diagnostics.tip import smoothed_velocity

    return np.array([smoothed_velocity(t[: k + 1], x[: k + 1], window) for k in range(len(t))])


def run_case(name, out: Path):
    cfg = load_config(None, COMMON + CASES[name])
    run_dir = out / name
    t0 = time.perf_counter()
    resume = (run_dir / "checkpoints").is_dir() and any((run_dir / "checkpoints").glob("ckpt_*.npz"))
    summ = Simulation(cfg, run_dir, resume=resume, force=True).run()
    ts = read_timeseries(run_dir / "timeseries.csv")
    t, v, d, y = ts["t"], ts["v"], ts["d_over_H"], ts["y_tip"]
    late = t > 2.0  # skip the initial relaxation of the φ profile
    return {"name": name, "overrides": CASES[name], "status": summ["status"], "steps": summ["step"],
            "wall_s": time.perf_counter() - t0,
            "v_max": float(np.nanmax(v[late])),
            "v_max_4": float(np.nanmax(smooth(t, ts["x_tip"], 4.0)[late])), "v_final": float(np.nanmean(v[-10:])),
            "t_085": float(t[late][np.argmax(v[late] > 0.85)]) if np.any(v[late] > 0.85) else None,
            "max_abs_y_tip": float(np.nanmax(np.abs(y))), "d_final": float(d[-1]),
            "W_over_Gamma0": summ["setup"]["W_over_Gamma0"], "strain": summ["setup"]["strain"],
            "series": {"t": t.tolist(), "v": v.tolist(), "d": d.tolist(), "x": ts["x_tip"].tolist()}}


def figures(results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def panel(names, fname, title):
        fig, ax = plt.subplots(figsize=(6, 4))
        for n in names:
            if n not in results:
                continue
            r = results[n]
            s = r["series"]
            t = np.array(s["t"])
            m = t > 2.0
            ax.plot(np.array(s["d"])[m], np.array(s["v"])[m], label=n)
        ax.axhline(C_R, ls="--", c="k", lw=0.8, label="$c_R$ linear")
        ax.axhline(1.0, ls=":", c="gray", lw=0.8)
        ax.set_xlabel("$d/H$")
        ax.set_ylabel("$v/c_s$")
        ax.set_ylim(0.3, 1.05)
        ax.legend(fontsize=8)
        ax.set_title(title)
        fig.tight_layout()
        fig.savefig(HERE / fname, dpi=120)
        plt.close(fig)

    panel(["default"], "default_velocity.png", "default strip: H = 40ξ, W/Γ0 = 2, KKL neo-Hookean")
    panel(["H20-dt8e-4", "H20-dt4e-4", "H20-gdelta3e-3", "H20-gdelta1e-2"], "convergence.png",
          "H = 20ξ: convergence in dt and $g_\\delta$")
    panel(["H20-W1.5", "H20-W2.0", "H20-W2.5", "H20-W3.0"], "load_scan.png", "$\\mathcal{W}/\\Gamma_0$ scan, H = 20ξ")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", nargs="*")
    ap.add_argument("--out", default=str(HERE / "runs"))
    a = ap.parse_args()
    out = Path(a.out)
    res_file = HERE / "results.json"
    results = json.loads(res_file.read_text()) if res_file.exists() else {}
    for name in a.only or CASES:
        r = run_case(name, out)
        results[name] = r
        print(f"{name}: v_max {r['v_max']:.4f} (4-window {r['v_max_4']:.4f}), t(v>0.85) {r['t_085']}, max|y_tip| {r['max_abs_y_tip']:.3f}, "
              f"{r['steps']} steps, {r['wall_s']:.0f} s", flush=True)
        res_file.write_text(json.dumps(results))
    figures(results)


if __name__ == "__main__":
    main()
