"""Validation of Γ(v) in the centred seed-crack setup (paper §3 Fig. 4a, Appendix B; SPEC Setups 2).

Checks, at CPU size (H = 20ξ, Δ = 0.2ξ, linear elastic energy, e_c = 0.1):

(a) a slow crack (𝒲/Γ0 = 1.1, β = 0.28) gives 𝒥/v → Γ0 = 4 e_c ξ ∫₀¹√w dφ within 3 %, for the KKL and
    the modified degradation functions, independently of the box side b (three boxes 0.3H, 0.45H, 0.6H);
(b) the J-integral and the dissipation estimate Γ0 + χ⁻¹ v ∫(∂_xφ)² dV agree within 5 % at v ≥ 0.3 c_s;
(c) Γ(v)/Γ0 against v/c_s for β = 0.28 and 2.8 with both degradation sets (paper Fig. 4a: flat for
    β = 0.28, steep for β = 2.8).

Each case is one run of ``dynfrac.simulation.Simulation`` (setup.kind = "centered") into
``$DYNFRAC_VALIDATION_RUNS/<case>`` (default /tmp/dynfrac-validation), then ``dynfrac.analysis.analyze_run``.
A finished run with the same configuration is reused, so the figures can be remade without re-running.
Writes validation/gamma_v_*.png and validation/gamma_v_results.json; the numbers are discussed in
validation/gamma_v.md.

Usage:  .venv/bin/python validation/gamma_v.py [--cases a,c] [--threads 1]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RUNS = Path(os.environ.get("DYNFRAC_VALIDATION_RUNS", "/tmp/dynfrac-validation"))

H, A_SEED = 20.0, 20.0
#: (name, degradation, β, 𝒲/Γ0, width, noise). noise = 0: a mirror-symmetric start, so the crack stays on
#: the node row y = 0; with the default 1e-6 noise it may settle between two rows (y = −Δ/2), where the
#: discrete wake is not fully broken (see gamma_v.md).
#: The modified set (g = φ⁴, g'(1) = 4) damages intact material wherever e_strain > e_c/4, so its load must
#: keep the far-field energy density 𝒲/H below e_c/4: 𝒲/Γ0 < 1.875 at H = 20ξ.
CASES = {
    "a": [("slow_kkl", "kkl", 0.28, 1.1, 90.0, 0.0), ("slow_modified", "modified", 0.28, 1.1, 90.0, 0.0),
          ("slow_modified_W0.9", "modified", 0.28, 0.9, 90.0, 0.0, 80.0)],
    "n": [("slow_kkl_noise", "kkl", 0.28, 1.1, 90.0, 1e-6), ("slow_modified_noise", "modified", 0.28, 1.1, 90.0, 1e-6)],
    "c": [("fast_kkl_b0.28", "kkl", 0.28, 1.5, 120.0, 1e-6), ("fast_modified_b0.28", "modified", 0.28, 1.5, 120.0, 1e-6),
          ("fast_kkl_b2.8", "kkl", 2.8, 3.0, 120.0, 1e-6), ("fast_modified_b2.8", "modified", 2.8, 1.7, 120.0, 1e-6)],
    # β = 2.8 at moderate speed (0.3–0.6 c_s): lower loads, where Γ(v) = 𝒲 is reached early
    "m": [("moderate_kkl_b2.8", "kkl", 2.8, 1.6, 90.0, 1e-6), ("moderate_kkl_b2.8_W2", "kkl", 2.8, 2.0, 90.0, 1e-6)],
}


def case_doc(degradation: str, beta: float, load: float, width: float, noise: float = 1e-6, max_time: float = 400.0,
             threads: int = 1, height: float = H, seed_half_length: float = A_SEED, every: int = 250) -> dict:
    """The configuration of one centred run (linear energy, e_c = 0.1, edge damping bands of 5ξ)."""
    return {"model": {"energy": "linear", "degradation": degradation, "e_c": 0.1, "beta": beta, "g_delta": 1e-3},
            "grid": {"height": height, "width": width},
            "loading": {"w_over_gamma0": load},
            "setup": {"kind": "centered", "crack_length": seed_half_length, "noise": noise, "seed": 0},
            "damping": {"left_width": 5.0, "right_width": 5.0},
            "run": {"max_time": max_time, "max_distance": 100.0, "progress": False, "threads": threads},
            "output": {"timeseries_every": every, "fields_every": 0.0, "checkpoint_every": 1_000_000,
                       "figures": False}}


def run_case(name: str, doc: dict, runs: Path = RUNS, log=print) -> dict:
    """Run (or reuse) one case; returns {"summary", "timeseries", "wall"}."""
    from dynfrac.analysis import analyze_run
    from dynfrac.io import config_from_dict, config_hash, read_timeseries
    from dynfrac.simulation import Simulation

    cfg = config_from_dict(doc)
    out = runs / name
    summ_path = out / "summary.json"
    wall = None
    reuse = False
    if summ_path.is_file():
        old = json.loads(summ_path.read_text())
        reuse = (old.get("status") == "finished" and old.get("config_hash") == config_hash(cfg)
                 and old.get("reason", "").startswith(("crack reached", "t =")))
    if not reuse:
        import shutil

        shutil.rmtree(out, ignore_errors=True)
        t0 = time.perf_counter()
        Simulation(cfg, out, log=lambda m: None).run()
        wall = time.perf_counter() - t0
        log(f"{name}: ran in {wall:.0f} s")
    else:
        log(f"{name}: reusing {out}")
    summary = analyze_run(out)
    return {"summary": summary, "timeseries": read_timeseries(out / "timeseries.csv"), "wall": wall, "dir": out}


def windowed_gamma_diss(r: dict) -> dict:
    """Γ_diss of a run made before the dissipation window existed, re-windowed after the fact.

    Those runs wrote Γ_diss over the whole right half x ≥ x_centre, which includes the frozen step in φ
    left at the seed's end. Behind the tip the wake is frozen (∂_tφ ≈ 0 once the tip has passed), so the
    part of ∫(∂_xφ)² dV left of x_tip(t) − L at time t equals that of the *final* checkpoint. Subtracting
    it gives the column the current code writes (window x ≥ x_tip − L, L = 0.3H; NaN until the window
    has left the seed end). Returns a corrected copy of the time series.
    """
    from dynfrac.io import list_checkpoints, read_checkpoint
    from dynfrac.setups import build_setup

    rd = r["dir"]
    from dynfrac.io import RunDirectory

    cfg = RunDirectory(rd).load_config()
    st = build_setup(cfg)
    _, path = list_checkpoints(rd / "checkpoints")[-1]
    s, _ = read_checkpoint(path)
    h = st.grid.spacing
    col = (np.gradient(np.asarray(s.phi, float), h, axis=1) ** 2).sum(axis=0) * h * h
    x = s.extra.get("x0", 0.0) + h * np.arange(st.grid.nx)
    col = np.where(x >= st.x_centre, col, 0.0)
    cum = np.concatenate([[0.0], np.cumsum(col)])  # cum[i] = Σ over columns < i
    ts = {k: np.array(v, copy=True) for k, v in r["timeseries"].items()}
    x_lo = ts["x_tip"] - st.diss_window
    i_lo = np.clip(np.ceil((x_lo - x[0]) / h - 1e-9).astype(int), 0, st.grid.nx)
    I_out = cum[i_lo]
    gd = ts["Gamma_diss"] - ts["v"] * I_out / st.params.chi
    ts["Gamma_diss"] = np.where(x_lo >= st.seed_end, gd, np.nan)
    return ts


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_slow(results: dict, path: Path):
    """(a)/(b): Γ/Γ0 of the slow cracks, all three boxes (corrected), the paper's 𝒥/v and Γ_diss."""
    from dynfrac.diagnostics.gamma import SKIP_DISTANCE, gamma_from_timeseries

    plt = _plt()
    n = len(results)
    nr = (n + 1) // 2
    fig, axes = plt.subplots(nr, 2, figsize=(11, 4 * nr), sharey=True, squeeze=False)
    axes = axes.ravel()
    for ax, (name, r) in zip(axes, results.items()):
        ts = r["timeseries"]
        G0 = r["summary"]["analysis"]["gamma"]["Gamma0"]
        gs = gamma_from_timeseries(ts, G0)
        x = np.asarray(ts["x_tip"], float)
        ok = x - x[0] >= SKIP_DISTANCE
        box = r["summary"]["setup"]["boxes"]
        for k, c in zip((1, 2, 3), ("C2", "C3", "C4")):
            ax.plot(gs["v_c"][ok], gs[f"Gamma_Jc{k}"][ok] / G0, ".", ms=3, color=c,
                    label=f"$(\\mathcal{{J}} - dE_{{box}}/dt)/v$, b = {box[k - 1]:.0f}ξ")
        ax.plot(gs["v"][ok], gs["Gamma_J"][ok] / G0, "x", ms=3, color="C0", alpha=0.6, label="$\\mathcal{J}/v$, b = 9ξ")
        ax.plot(gs["v_c"][ok], gs["Gamma_diss"][ok] / G0, "-", color="C1", lw=2,
                label="$\\Gamma_0 + \\chi^{-1}v\\int(\\partial_x\\phi)^2dV$")
        ax.plot(gs["v_c"][ok], gs["Gamma_E"][ok] / G0, "-", color="C5", lw=1.2,
                label="energy consumed / growth (global)")
        g = r["summary"]["analysis"]["gamma"]["low_speed"]
        if g["intercept_Gamma_Jc_over_Gamma0"] is not None:
            vv = np.linspace(0, 0.6, 10)
            ax.plot(vv, g["intercept_Gamma_Jc_over_Gamma0"] + g["slope"] * vv, "k--", lw=0.8,
                    label=f"linear fit v ≤ 0.5: Γ(0)/Γ0 = {g['intercept_Gamma_Jc_over_Gamma0']:.3f}")
        ax.axhline(1.0, color="gray", lw=0.6)
        ax.axhspan(0.97, 1.03, color="gray", alpha=0.12)
        ax.set_xlim(0, 1.0)
        ax.set_ylim(0.6, 1.2)
        ax.set_xlabel("$v/c_s$")
        ax.set_title(f"{name}: W/Γ0 = {r['summary']['setup']['W_over_Gamma0']:.2f}, β = 0.28, H = 20ξ, final y_tip = "
                     f"{r['summary']['analysis']['tip_series']['y_tip_end']:.2f}ξ", fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
    for ax in axes[n:]:
        ax.axis("off")
    axes[0].set_ylabel("$\\Gamma/\\Gamma_0$")
    fig.tight_layout()
    fig.savefig(path, dpi=120, metadata={"Software": None})
    plt.close(fig)


def figure_fig4a(results: dict, path: Path):
    """(c): Γ(v)/Γ0 of every case, speed-bin means of the corrected J (lines) and Γ_diss (dashed)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    styles = {("kkl", 0.28): ("C0", "s"), ("modified", 0.28): ("C1", "o"),
              ("kkl", 2.8): ("C3", "s"), ("modified", 2.8): ("C2", "o")}
    seen = set()
    for name, r in results.items():
        m = r["summary"]["model"]
        key = (m["degradation"], round(m["beta"], 3))
        col, mk = styles[key]
        b = r["summary"]["analysis"]["gamma"]["bins"]
        v = np.array(b["v_c"], float)
        gc = np.array([np.nan if x is None else x for x in b["Gamma_Jc_over_Gamma0"]], float)
        gd = np.array([np.nan if x is None else x for x in b["Gamma_diss_over_Gamma0"]], float)
        n = np.array(b["n_Jc"])
        ok = n >= 2
        lab = None if key in seen else f"{m['degradation'].upper() if m['degradation'] == 'kkl' else 'modified'}, β = {m['beta']:g}"
        seen.add(key)
        ax.plot(v[ok], gc[ok], mk + "-", color=col, ms=4, label=lab)
        ax.plot(v[ok], gd[ok], "--", color=col, lw=0.9)
    ax.axhline(1.0, color="gray", lw=0.6)
    ax.set_xlabel("$v/c_s$")
    ax.set_ylabel("$\\Gamma(v)/\\Gamma_0$")
    ax.set_xlim(0, 1)
    ax.set_title("Γ(v): J-integral with the box term removed (symbols), dissipation formula (dashed)\n"
                 "linear energy, e_c = 0.1, H = 20ξ, Δ = 0.2ξ", fontsize=9)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120, metadata={"Software": None})
    plt.close(fig)


def json_safe_(obj):
    from dynfrac.analysis import json_safe

    return json_safe(obj)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="a,n,c")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--runs", type=Path, default=RUNS)
    a = ap.parse_args(argv)
    groups = [g.strip() for g in a.cases.split(",") if g.strip()]
    results: dict = {}
    numbers: dict = {}
    res_path = HERE / "gamma_v_results.json"
    if res_path.is_file():
        numbers = json.loads(res_path.read_text())
    for grp in groups:
        results[grp] = {}
        for name, deg, beta, load, width, noise, *mt in CASES[grp]:
            r = run_case(name, case_doc(deg, beta, load, width, noise, *(mt or [400.0]), threads=a.threads), a.runs)
            results[grp][name] = r
            an = r["summary"]["analysis"]
            if "diss_window" not in r["summary"]["setup"]:  # a run of the older Γ_diss column: re-window it
                from dynfrac.diagnostics.gamma import gamma_measurements

                r["timeseries"] = windowed_gamma_diss(r)
                g_post = gamma_measurements(r["timeseries"], an["gamma"]["Gamma0"])
                g_post["Gamma_diss_snapshot"] = an["gamma"].get("Gamma_diss_snapshot")
                an["gamma"] = json.loads(json.dumps(json_safe_(g_post)))
                an["gamma_diss_rewindowed"] = True
            g = an["gamma"]
            numbers[name] = {"gamma_diss_rewindowed": bool(an.get("gamma_diss_rewindowed")), "degradation": deg, "beta": beta, "W_over_Gamma0": load, "width": width, "height": H,
                             "noise": noise, "y_tip_end": an["tip_series"]["y_tip_end"],
                             "wall_s": r["wall"], "status": r["summary"]["status"], "reason": r["summary"]["reason"],
                             "state": an["state"], "v_max": an["tip_series"]["v_max"],
                             "low_speed": g["low_speed"], "b_independence": g["b_independence"],
                             "agreement": g["agreement"],
                             "bins": {k: g["bins"][k] for k in ("v_c", "Gamma_Jc_over_Gamma0", "Gamma_diss_over_Gamma0",
                                                               "n_Jc", "v", "Gamma_J_over_Gamma0")}}
            ls, bi, ag = g["low_speed"], g["b_independence"], g["agreement"]
            print(f"{name}: Γ0 = {g['Gamma0']:.4f}; low speed (v_c ≈ {ls['v_c_mean']}) Γ_Jc/Γ0 = "
                  f"{ls['mean_Gamma_Jc_over_Gamma0']}, Γ_J/Γ0 = {ls['mean_Gamma_J_over_Gamma0']}, "
                  f"Γ_diss/Γ0 = {ls['mean_Gamma_diss_over_Gamma0']}, intercept {ls['intercept_Gamma_Jc_over_Gamma0']}; "
                  f"b: {bi}; agreement: {ag}; v_max {an['tip_series']['v_max']}; state {an['state']}", flush=True)
    slow = results.get("a", {})  # the "n" runs (1e-6 noise) are within 1 % of these: numbers in the JSON only
    if slow:
        figure_slow(slow, HERE / "gamma_v_slow.png")
    allr = {k: v for grp in results.values() for k, v in grp.items()}
    if allr:
        figure_fig4a(allr, HERE / "gamma_v_fig4a.png")
    from dynfrac.analysis import json_safe
    from dynfrac.io import atomic_write_json

    atomic_write_json(res_path, json_safe(numbers))
    return 0


if __name__ == "__main__":
    sys.exit(main())
