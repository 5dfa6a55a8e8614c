"""First paper-size ℓ = 0 runs with the new time stepping (issue 12, item 1): measure what the tip path does.

Usage:  .venv/bin/python validation/oscillation/analyze_first.py RUN [RUN ...]
Writes validation/oscillation/results.json (one entry per run, the fields issue 12 asks for) and
validation/oscillation/first_runs.png (v against d/H; the lab-frame tip path; the path's spectrum).

Measurements, without an amplitude threshold: the tip's lateral deviation δy = y_tip − median(y_tip)
over sliding 50ξ windows of crack travel (max |δy|: the envelope, so growth or decay shows), and the
amplitude spectrum of δy(x) over the last 40 % of the travel (x resampled uniformly at 0.1ξ, Hann window,
the mean removed): its strongest wavelength between 5ξ and 60ξ and that line's amplitude.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def measure(run: Path) -> dict:
    from dynfrac.analysis import analyze_run
    from dynfrac.io import read_timeseries

    summ = json.loads((run / "summary.json").read_text())
    cfg = (run / "config.toml").read_text()
    ts = read_timeseries(run / "timeseries.csv")
    x, y, v, t = (np.asarray(ts[k], float) for k in ("x_tip", "y_tip", "v", "t"))
    H = summ["setup"].get("height", 200.0) if isinstance(summ.get("setup"), dict) else 200.0
    an = analyze_run(run, figures=False)["analysis"]
    y0 = float(np.median(y))
    dy = y - y0
    # envelope: max |δy| per 50ξ of travel
    edges = np.arange(x[0], x[-1] + 50.0, 50.0)
    env = [(float(a), float(np.max(np.abs(dy[(x >= a) & (x < a + 50.0)]))))
           for a in edges[:-1] if np.any((x >= a) & (x < a + 50.0))]
    # spectrum of the last 40 % of the travel
    x0 = x[0] + 0.6 * (x[-1] - x[0])
    m = x >= x0
    xs = np.arange(x[m][0], x[m][-1], 0.1)
    ys = np.interp(xs, x[m], dy[m])
    ys = ys - ys.mean()
    w = np.hanning(ys.size)
    spec = np.abs(np.fft.rfft(ys * w)) * 2.0 / w.sum()
    k = np.fft.rfftfreq(ys.size, d=0.1)
    band = (k > 1 / 60.0) & (k < 1 / 5.0)
    j = int(np.argmax(np.where(band, spec, 0.0)))
    lam, amp = (1.0 / k[j], float(spec[j])) if band.any() else (None, None)
    state = an.get("state")
    return {"run": str(run), "energy": "linear" if 'energy = "linear"' in cfg else "neo-hookean",
            "degradation": "modified" if 'degradation = "modified"' in cfg else "kkl",
            "height": H, "width": summ["setup"].get("width") if isinstance(summ.get("setup"), dict) else None,
            "w_over_gamma0": _toml_value(cfg, "w_over_gamma0"), "g_delta": summ["model"]["g_delta"],
            "dt": summ["time_step"]["dt"], "phi_substeps": summ["time_step"]["phi_substeps"],
            "state": state, "status": summ["status"], "reason": summ["reason"],
            "d_over_H": summ["d_over_H"], "t": summ["t"], "v_end": summ["v"], "v_max": summ["v_max"],
            "wavelength": lam, "amplitude": amp, "spectrum_window_x": [float(x0), float(x[-1])],
            "max_abs_dy_last_50xi": env[-1][1] if env else None, "envelope": env,
            "v_c": None, "y_median": y0, "wall_s": summ.get("wall_seconds_total"),
            "_series": (t, x, y, v, H, xs, ys, k, spec)}


def _toml_value(text: str, key: str):
    for line in text.splitlines():
        if line.strip().startswith(key + " ="):
            return float(line.split("=", 1)[1].split("#")[0])
    return None


def figure(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8.5, 9.0))
    for n, r in enumerate(results):
        t, x, y, v, H, xs, ys, k, spec = r["_series"]
        lab = f"$\\mathcal{{W}}/\\Gamma_0$ = {r['w_over_gamma0']:g}, g_δ = {r['g_delta']:g}"
        d = (x - x[0]) / H
        axes[0].plot(d, v, lw=1.0, color=f"C{n}", label=lab)
        late = x > x[0] + 20.0  # after the seed tip's first 20ξ (it settles from y = 0 onto y = −Δ/2)
        axes[1].plot(x[late], y[late] - r["y_median"], lw=0.8, color=f"C{n}", label=lab)
        axes[2].semilogy(1.0 / np.maximum(k[1:], 1e-9), spec[1:], lw=1.0, color=f"C{n}", label=lab)
    axes[0].axhline(0.9325, color="0.5", ls=":", lw=1.0, label="$c_R$ = 0.9325 $c_s$")
    axes[0].set_xlabel("d / H")
    axes[0].set_ylabel("v / $c_s$")
    axes[0].set_ylim(0.0, 1.0)
    axes[0].legend(fontsize=8, loc="lower right")
    axes[0].set_title("ℓ = 0 (linear energy), modified degradation, W = H = 200ξ, β = 0.28", fontsize=10)
    axes[1].set_xlabel("$x_{tip}$ (lab frame, ξ)")
    axes[1].set_ylabel("$y_{tip}$ − median  (ξ)")
    axes[1].set_title("tip path (the first 20ξ, where the seed tip settles onto y = −Δ/2, left out)", fontsize=9)
    axes[1].legend(fontsize=8)
    axes[2].set_xlim(2, 100)
    axes[2].set_xscale("log")
    axes[2].set_xlabel("wavelength of the tip path's deviation (ξ), last 40 % of the travel")
    axes[2].set_ylabel("amplitude (ξ)")
    axes[2].axvline(13.0, color="0.5", ls=":", lw=1.0, label="paper: λ ≈ 13ξ")
    axes[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv) -> int:
    results = [measure(Path(a)) for a in argv]
    figure(results, HERE / "first_runs.png")
    clean = [{k: v for k, v in r.items() if k != "_series"} for r in results]
    (HERE / "results.json").write_text(json.dumps(clean, indent=1))
    for r in clean:
        print(json.dumps({k: r[k] for k in ("w_over_gamma0", "g_delta", "dt", "state", "d_over_H", "v_end", "v_max",
                                            "wavelength", "amplitude", "max_abs_dy_last_50xi", "wall_s")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
