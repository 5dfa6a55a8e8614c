"""Collect the reproduction sweeps (issue 5) into results.json and figures beside this file.

    python validation/reproductions/summarize.py [--studies DIR]     # DIR default: validation/studies

For every sweep directory DIR/<name>/ (written by ``queue.sh``) it re-runs ``dynfrac analyze`` on each point
whose summary has no analysis yet, then records per point: the axis values, status and reason, v_max,
d/H, crack state, v_c (oscillation onset), v_split, half-angle, λ, A; it draws v/c_s against d/H per
sequence (paper Figs. 1f, 5c) with the split points marked, and copies each sweep's own study figure.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(ROOT))

SEQUENCES = ("kkl-sequence", "ell0-sequence", "ell0-high", "vc-gdelta", "phase-diagram-coarse")


def _num(v):
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def collect(sweep: Path) -> list[dict]:
    from dynfrac.analysis import analyze_run

    spec = json.loads((sweep / "sweep.json").read_text())
    keys = list(spec.get("keys") or spec.get("axes", {}).keys())
    rows = []
    for pdir in sorted((sweep / "points").iterdir()):
        sj = pdir / "summary.json"
        point = json.loads((pdir / "point.json").read_text()) if (pdir / "point.json").is_file() else {}
        row = {"point": pdir.name, **(point.get("values") or {})}
        if not sj.is_file():
            row["status"] = "pending"
            rows.append(row)
            continue
        s = json.loads(sj.read_text())
        if "analysis" not in s or "v_fork" not in (s["analysis"].get("path") or {}):
            analyze_run(pdir, figures=True)
            s = json.loads(sj.read_text())
        a = s.get("analysis") or {}
        path, split = a.get("path") or {}, a.get("split") or {}
        row.update({"status": s.get("status"), "reason": s.get("reason"), "steps": s.get("step"),
                    "v_max": _num(s.get("v_max")), "d_over_H": _num(s.get("d_over_H")), "state": a.get("state"),
                    "v_c": _num(path.get("v_c")), "v_split": _num(path.get("v_split")), "v_fork": _num(path.get("v_fork")),
                    "wavelength": _num(path.get("wavelength")), "amplitude": _num(path.get("amplitude")),
                    "half_angle": _num(split.get("half_angle")), "split_x": _num(split.get("split_x")),
                    "symmetric": split.get("symmetric"), "wall_s": _num(s.get("wall_seconds_total")),
                    "node_steps_per_second": _num(s.get("node_steps_per_second"))})
        rows.append(row)
    return rows


def velocity_figure(runs: list[tuple[Path, dict]], out_png: Path, label_key: str, title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dynfrac.io import read_timeseries

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for k, (sweep, r) in enumerate(runs):
        ts_path = sweep / "points" / r["point"] / "timeseries.csv"
        if not ts_path.is_file():
            continue
        ts = read_timeseries(ts_path)
        d, v = ts["d_over_H"], ts["v"]
        lab = f"{label_key} = {r.get(label_key)}: {r.get('state')}"
        ax.plot(d, v, color=f"C{k}", lw=1.0, label=lab)
        if r.get("split_x") is not None:
            x0 = ts["x_tip"][0]
            H = (ts["x_tip"][-1] - x0) / d[-1] if d[-1] else float("nan")
            ds = (r["split_x"] - x0) / H
            ax.plot([ds], [r["v_fork"]], "v", color=f"C{k}", ms=9, mec="k")
            ax.plot([ds - 5.0 / H], [r["v_split"]], "o", color=f"C{k}", ms=5, mec="k")
    ax.set_xlabel("d/H")
    ax.set_ylabel("v/c_s")
    ax.set_ylim(0, 1.1)
    ax.axhline(1.0, color="k", lw=0.5)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title + "  (▼: fork of the split, ●: v_split 5ξ before it)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--studies", type=Path, default=ROOT / "validation" / "studies")
    a = ap.parse_args(argv)
    res_path = HERE / "results.json"
    results = json.loads(res_path.read_text()) if res_path.is_file() else {}
    for name in SEQUENCES:
        sweep = a.studies / name
        if not (sweep / "sweep.json").is_file():
            continue
        rows = collect(sweep)
        results[name] = rows
        for r in rows:
            print(name, {k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items() if k != "reason"})
        if all(r.get("status") not in (None, "pending") for r in rows) and (HERE / f"{name}.toml").is_file():
            # every point done: rerun the sweep (it skips finished points) so that its results.csv and
            # figure.png are rebuilt from the re-analysed summaries
            subprocess.run([sys.executable, "-m", "dynfrac", "sweep", str(HERE / f"{name}.toml"), "--out", str(sweep),
                            "--workers", "1"], check=False, stdout=subprocess.DEVNULL)
        if (sweep / "figure.png").is_file():
            shutil.copyfile(sweep / "figure.png", HERE / f"{name}.png")
        if name == "kkl-sequence":
            velocity_figure([(sweep, r) for r in rows], HERE / f"{name}_velocity.png", "loading.w_over_gamma0",
                            "KKL, neo-Hookean, H = 60ξ")
        if name in ("ell0-sequence", "ell0-high"):  # one figure for both l = 0 sweeps
            runs = [(a.studies / nm, r) for nm in ("ell0-sequence", "ell0-high") for r in results.get(nm, [])
                    if (a.studies / nm / "sweep.json").is_file()]
            velocity_figure(runs, HERE / "ell0-sequence_velocity.png", "loading.w_over_gamma0",
                            "ℓ = 0 modified, H = 60ξ")
        if name == "vc-gdelta":
            velocity_figure([(sweep, r) for r in rows], HERE / f"{name}_velocity.png", "model.g_delta",
                            "KKL, 𝒲/Γ0 = 4, H = 40ξ")
        with open(HERE / f"{name}.csv", "w", newline="") as fh:
            cols = sorted({k for r in rows for k in r}, key=lambda c: (c not in ("point",), c))
            w = csv.DictWriter(fh, fieldnames=cols)
            w.writeheader()
            w.writerows(rows)
    res_path.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
