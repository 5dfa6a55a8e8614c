"""Validation of ε_yy(x, y = 0) ahead of a fast ℓ = 0 crack (paper Appendix C, Fig. C1).

LEFM: the singular mode-I contribution to ε_yy(x > 0, 0) ahead of a crack moving at v is negative when
v/c_s > ½(√((c_d/c_s)² + 8) − c_d/c_s) = 0.732 (c_d = 2c_s, the linear energy); far ahead ε_yy > 0 (the
grip strain), and near the tip the dissipation zone makes it positive again: ε_yy is non-monotonic and
negative at intermediate x. The paper shows this for v = 0.87 c_s at H = W = 2000ξ with a minimum near
x ≈ 4.5ξ.

Here, at CPU size: the treadmill strip (setup.kind = "strip"), linear energy (ℓ = 0), modified degradation
(g = φ⁴, w = 1 − φ), e_c = 0.1, β = 0.28, H = 40ξ, W = 80ξ, Δ = 0.2ξ, 𝒲/Γ0 = 1.6 (the crack accelerates
through 0.87 c_s). Field snapshots every 1 ξ/c_s; every snapshot whose tip speed (centred 1 ξ/c_s
least-squares slope of x_tip(t)) lies within ±0.02 c_s of 0.87 c_s is measured with
``dynfrac.diagnostics.fields.snapshot_measurements`` (ε_yy from ``diagnostics.fields.eps_yy_ahead``, element
centres, mean of the two element rows around y = 0) and the profiles, interpolated onto a common
x − x_tip grid, are averaged. The LEFM reference is the steady K-field (``diagnostics.lefm.steady_mode_i``)
with G = 0.9Γ0 (the modified set's Γ(0.87c_s) measured with the J-integral in validation/gamma_v.md) plus
the far-field strain.

Run into ``$DYNFRAC_VALIDATION_RUNS/eps_yy`` (default /tmp/dynfrac-validation; reused when finished with the
same configuration). Writes validation/eps_yy.png and validation/eps_yy_results.json; discussed in
validation/eps_yy.md.

Usage:  .venv/bin/python validation/eps_yy.py [--threads 1] [--load 1.6] [--height 40]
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
V_TARGET, V_TOL = 0.87, 0.02


def strip_doc(load=1.6, height=40.0, width=80.0, max_time=120.0, threads=1, degradation="modified") -> dict:
    return {"model": {"energy": "linear", "degradation": degradation, "e_c": 0.1, "beta": 0.28, "g_delta": 1e-3},
            "grid": {"height": height, "width": width},
            "loading": {"w_over_gamma0": load},
            "setup": {"kind": "strip", "noise": 1e-6, "seed": 0},
            "run": {"max_time": max_time, "max_distance": 100.0, "progress": False, "threads": threads},
            "output": {"timeseries_every": 125, "fields_every": 1.0, "checkpoint_every": 1_000_000,
                       "figures": False}}


def run(doc: dict, out: Path, log=print):
    from dynfrac.io import config_from_dict, config_hash
    from dynfrac.simulation import Simulation

    cfg = config_from_dict(doc)
    summ = out / "summary.json"
    resume = False
    if summ.is_file():
        old = json.loads(summ.read_text())
        if old.get("config_hash") == config_hash(cfg) and old.get("status") == "finished":
            if old.get("t", 0.0) >= cfg.run.max_time - 1e-9:
                log(f"reusing {out}")
                return None
            resume = True  # the same run, to a later max_time: continue it from its last checkpoint
            log(f"extending {out} from t = {old.get('t'):.4g} to {cfg.run.max_time:g}")
    if not resume:
        import shutil

        shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    Simulation(cfg, out, log=lambda m: None, resume=resume).run()
    wall = time.perf_counter() - t0
    log(f"ran in {wall:.0f} s")
    return wall


def lefm_eps_yy(d: np.ndarray, v: float, G: float, c_d: float = 2.0, dy: float = 1e-4) -> np.ndarray:
    """Singular steady-state ε_yy(x = d > 0, y = 0) of a mode-I crack with energy release rate G at speed v."""
    from dynfrac.diagnostics.lefm import _alphas, rayleigh_function, steady_mode_i

    ad, _ = _alphas(v, c_d)
    K = np.sqrt(2.0 * rayleigh_function(v, c_d) * G / (v * v * ad))
    up = steady_mode_i(d, np.full_like(d, dy), K, v, c_d)[1]
    dn = steady_mode_i(d, np.full_like(d, -dy), K, v, c_d)[1]
    return (up - dn) / (2.0 * dy)


def measure(out: Path, v_target=V_TARGET, v_tol=V_TOL, intact_ahead=0.99):
    """ε_yy profiles of every snapshot with |v − v_target| ≤ v_tol; their mean on a common grid.

    Snapshots with damage ahead of the tip within the profile's range (min φ < ``intact_ahead`` over
    x_tip + 3ξ ≤ x ≤ x_tip + H/2 + 2ξ, all y; the tip's own process zone reaches ~2ξ ahead) are left out and listed in ``skipped``: the strip's original
    right edge keeps a damaged spot on y = 0 that the tip later runs into (see eps_yy.md).
    """
    from dynfrac.diagnostics.fields import snapshot_measurements
    from dynfrac.diagnostics.gamma import tip_speed
    from dynfrac.io import RunDirectory, open_fields, read_timeseries
    from dynfrac.setups import build_setup

    rd = RunDirectory(out)
    cfg = rd.load_config()
    params = cfg.model_params()
    setup = build_setup(cfg)
    ts = read_timeseries(rd.timeseries)
    vc = tip_speed(ts["t"], ts["x_tip"], 1.0)
    ds = open_fields(rd.fields)
    steps = np.asarray(ds["step"].values)
    grid = np.arange(0.1, 0.5 * setup.height + 1e-9, 0.1)
    prof, info, skipped = [], [], []
    for k, st in enumerate(steps):
        row = np.nonzero(ts["step"] == st)[0]
        if not row.size:
            continue
        v = float(vc[row[0]])
        if not (np.isfinite(v) and abs(v - v_target) <= v_tol):
            continue
        snap = ds.isel(time=k)
        arrs = {f: np.asarray(snap[f].values, dtype=np.float64) for f in ("phi", "ux", "uy", "vx", "vy")}
        x0 = float(snap["x_offset"].values)
        m = snapshot_measurements(arrs, x0, setup, params, v)
        xs = x0 + setup.grid.spacing * np.arange(setup.grid.nx)
        near = (xs >= m["tip"]["x"] + 3.0) & (xs <= m["tip"]["x"] + 0.5 * setup.height + 2.0)
        phi_ahead = float(arrs["phi"][:, near].min()) if near.any() else 1.0
        if phi_ahead < intact_ahead:
            j, i = np.unravel_index(np.argmin(np.where(near[None, :], arrs["phi"], 2.0)), arrs["phi"].shape)
            skipped.append({"t": float(snap["time"].values), "v": v, "phi_min_ahead": phi_ahead,
                            "at_x_minus_tip": float(xs[i] - m["tip"]["x"]), "at_y": float(setup.y0 + j * setup.grid.spacing)})
            continue
        e = m["eps_yy"]
        d, y = np.asarray(e["x_minus_tip"]), np.asarray(e["eps_yy"])
        prof.append(np.interp(grid, d, y, left=np.nan, right=np.nan))
        info.append({"step": int(st), "t": float(snap["time"].values), "v": v, "x_tip": m["tip"]["x"],
                     "y_tip": m["tip"]["y"], "eps_min": e["min"], "x_min": e["x_min"], "negative": e["negative"],
                     "Gamma_diss": m["Gamma_diss_snapshot"], "split": m["split"].get("split")})
    return setup, params, ts, vc, grid, np.array(prof), info, skipped


def summarise(grid, mean, strain):
    """Minimum (over d ≥ 0.5ξ), its position, the sign changes of ε_yy and the negative range."""
    ok = np.isfinite(mean) & (grid >= 0.5)
    g, e = grid[ok], mean[ok]
    k = int(np.argmin(e))
    neg = e < 0
    out = {"min": float(e[k]), "x_min": float(g[k]), "negative": bool(neg.any()),
           "far_field_strain": strain, "eps_at_max_x": float(e[-1]), "x_max": float(g[-1])}
    if neg.any():
        out["negative_range"] = [float(g[neg][0]), float(g[neg][-1])]
    sc = np.nonzero(np.diff(np.sign(e)) != 0)[0]
    out["sign_changes_x"] = [float(g[i] - e[i] * (g[i + 1] - g[i]) / (e[i + 1] - e[i])) for i in sc]
    # where the profile dips below the grip strain
    return out


def figure(grid, prof, mean, info, lefm, strain, path: Path, title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, xmax in zip(axes, (grid[-1], 12.0)):
        if len(prof):  # the snapshots as one family: a single legend entry (31 entries covered the plot)
            ts_, vs_ = [i["t"] for i in info], [i["v"] for i in info]
            fam = (f"{len(prof)} snapshots, t = {min(ts_):.0f}–{max(ts_):.0f}, v = {min(vs_):.3f}–{max(vs_):.3f}"
                   if xmax > 12 else None)
            for k, p in enumerate(prof):
                ax.plot(grid, p, lw=0.6, alpha=0.4, color="0.55", label=fam if k == 0 else None)
        ax.plot(grid, mean, "k-", lw=2, label="mean")
        if lefm is not None:
            ax.plot(grid, lefm, "r--", lw=1.2, label="LEFM K-field (G = 0.9Γ0) + grip strain")
        ax.axhline(0.0, color="gray", lw=0.6)
        ax.axhline(strain, color="b", ls=":", lw=0.8, label="grip strain 2δ_y/H")
        ax.set_xlim(0, xmax)
        ax.set_xlabel("$(x - x_{tip})/\\xi$")
        ax.set_ylabel("$\\epsilon_{yy}(x, y = 0)$")
        if xmax <= 12:
            m = np.isfinite(mean) & (grid <= xmax) & (grid >= 0.5)
            lo, hi = np.nanmin(mean[m]), np.nanmax(mean[m])
            ax.set_ylim(lo - 0.3 * (hi - lo) - 1e-3, min(hi, strain * 3) + 0.2 * (hi - lo))
            ax.set_title("zoom", fontsize=9)
        else:
            ax.set_title("whole profile", fontsize=9)
            ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120, metadata={"Software": None})
    plt.close(fig)


def replot(tag: str) -> Path:
    """Redraw eps_yy<TAG>.png from eps_yy<TAG>_results.json (mean and LEFM profiles; the single snapshots'
    profiles are not stored there)."""
    res = json.loads((HERE / f"eps_yy{tag}_results.json").read_text())
    pr = res["profile"]
    grid = np.asarray(pr["x_minus_tip"], float)
    mean = np.asarray([np.nan if x is None else x for x in pr["eps_yy_mean"]], float)
    lefm = np.asarray([np.nan if x is None else x for x in pr["eps_yy_lefm"]], float)
    g = res["config"]["grid"]
    title = (f"linear energy (ℓ = 0), modified, β = 0.28, H = {g['height']:g}ξ; mean of {len(res['snapshots'])} "
             f"snapshots at v = {res['v_mean']:.3f} c_s")
    out = HERE / f"eps_yy{tag}.png"
    figure(grid, [], mean, [], lefm, res["mean_profile"]["far_field_strain"], out, title)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replot", metavar="TAG", default=None,
                    help="only redraw eps_yy<TAG>.png from its results JSON (no run)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--load", type=float, default=1.6)
    ap.add_argument("--height", type=float, default=40.0)
    ap.add_argument("--max-time", type=float, default=120.0)
    ap.add_argument("--g-over-gamma0", type=float, default=0.9,
                    help="G/Γ0 of the LEFM reference: Γ(0.87 c_s) of the modified set, validation/gamma_v.md")
    ap.add_argument("--runs", type=Path, default=RUNS)
    ap.add_argument("--width", type=float, default=None, help="strip width W (default 2H)")
    ap.add_argument("--tag", default="", help="suffix of the output files (eps_yy<TAG>.png, eps_yy<TAG>_results.json)")
    ap.add_argument("--from-run", type=Path, default=None, help="measure this existing run directory instead")
    a = ap.parse_args(argv)
    if a.replot is not None:
        print(replot(a.replot))
        return 0
    if a.from_run is not None:  # measure a run made elsewhere (e.g. a paper-size oscillation run)
        import tomllib

        out = a.from_run
        doc = tomllib.loads((out / "config.toml").read_text())
        wall = json.loads((out / "summary.json").read_text()).get("wall_seconds_total")
        a.load = doc["loading"]["w_over_gamma0"]
    else:
        doc = strip_doc(a.load, a.height, a.width or 2.0 * a.height, a.max_time, a.threads)
        out = a.runs / f"eps_yy_H{a.height:g}_W{a.load:g}"
        wall = run(doc, out)
    setup, params, ts, vc, grid, prof, info, skipped = measure(out)
    from dynfrac.analysis import analyze_run, json_safe
    from dynfrac.io import atomic_write_json

    an = analyze_run(out)["analysis"]
    res = {"config": doc, "wall_s": wall, "run_dir": str(out), "state": an["state"],
           "v_max": an["tip_series"]["v_max"], "snapshots": info, "skipped_snapshots": skipped,
           "v_target": V_TARGET, "v_tol": V_TOL}
    print(f"state {an['state']}, v_max {an['tip_series']['v_max']:.3f}, snapshots near v = {V_TARGET}: {len(info)}"
          f" used, {len(skipped)} skipped (damage ahead): {skipped}")
    if len(prof):
        mean = np.nanmean(prof, axis=0)
        G = a.g_over_gamma0 * params.Gamma0
        v = float(np.mean([i["v"] for i in info]))
        lefm = lefm_eps_yy(grid, v, G, params.c_d) + setup.strain
        res["mean_profile"] = summarise(grid, mean, setup.strain)
        res["lefm_profile"] = summarise(grid, lefm, setup.strain)
        res["v_mean"], res["G_lefm"], res["G_lefm_over_Gamma0"] = v, G, a.g_over_gamma0
        res["Gamma_diss_snapshot_mean"] = float(np.nanmean([np.nan if i["Gamma_diss"] is None else i["Gamma_diss"]
                                                            for i in info]))
        res["sign_change_speed_lefm"] = 0.5 * (np.sqrt(params.c_d ** 2 + 8.0) - params.c_d)
        res["profile"] = {"x_minus_tip": grid[::2], "eps_yy_mean": mean[::2], "eps_yy_lefm": lefm[::2]}
        for i in info:
            print(f"  t = {i['t']:.0f} v = {i['v']:.3f}: min ε_yy = {i['eps_min']:.4g} at x − x_tip = "
                  f"{i['x_min']:.2f}ξ, negative: {i['negative']}")
        print("mean profile:", res["mean_profile"])
        print("LEFM + grip strain:", res["lefm_profile"])
        title = (f"linear energy (ℓ = 0), modified, β = 0.28, H = {setup.height:g}ξ, "
                 f"W/Γ0 = {a.load:g}; v = {v:.3f} c_s ({len(info)} snapshots)")
        figure(grid, prof, mean, info, lefm, setup.strain, HERE / f"eps_yy{a.tag}.png", title)
    # the speed history, for the record
    res["v_history"] = {"t": ts["t"][::20], "v_c": vc[::20], "x_tip": ts["x_tip"][::20]}
    atomic_write_json(HERE / f"eps_yy{a.tag}_results.json", json_safe(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
