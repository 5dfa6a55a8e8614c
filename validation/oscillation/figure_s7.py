"""Session-7 figure: (a) the paper's Fig. 1 box (KKL neo-Hookean, H = 300ξ, W = 600ξ, W/Γ0 = 2.5) — v against
d/H as far as it ran, beside the H = 100–150ξ strips; (b) the shortest-W check at H = 60ξ, W/Γ0 = 2.5: the
lateral deviation δy(x) at W = 90ξ and 180ξ (W = 120ξ: the recorded numbers, its series was not kept).
Reads series/*.npz and results.json (written by analyze.py).   Usage: python validation/oscillation/figure_s7.py
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

HERE = Path(__file__).resolve().parent


def series(name):
    p = HERE / "series" / f"{name}.npz"
    return dict(np.load(p)) if p.exists() else None


def main() -> int:
    res = {r["run"]: r for r in json.loads((HERE / "results.json").read_text())}
    fig, (a, b) = plt.subplots(2, 1, figsize=(9.0, 8.5))
    for name, lab, st in (("kkl_H300_W2.5", "H = 300ξ (the paper's box), W/Γ0 = 2.5", dict(color="k", lw=1.6)),
                          ("kkl_H150_W2.5", "H = 150ξ, 2.5 (tip-split)", dict(color="C3", lw=1.0)),
                          ("kkl_H150_W2.3", "H = 150ξ, 2.3 (oscillating)", dict(color="C1", lw=1.0)),
                          ("kkl_H100_W2.2", "H = 100ξ, 2.2 (oscillating)", dict(color="C0", lw=1.0))):
        S = series(name)
        if S is None:
            continue
        r = res.get(name, {})
        extra = f", stopped at d/H = {r['d_over_H']:.2f}" if name == "kkl_H300_W2.5" and r else ""
        a.plot(S["d"], S["v"], label=lab + extra, **st)
    a.axhline(0.92, color="0.3", ls="--", lw=0.8, label="paper: v_c ≈ 0.92 $c_s$ (H = 300ξ, 2.5)")
    a.set(xlabel="d / H", ylabel="v / $c_s$ (4ξ/$c_s$ centred S–G)", ylim=(0.6, 1.0), xlim=(0, 4),
          title="KKL neo-Hookean, β = 0.28, g_δ = 10⁻², W = 2H: crack speed against travel")
    a.legend(fontsize=8, loc="lower right")
    for n, (name, lab) in enumerate((("kkl_H60_W2.5_W90", "W = 90ξ (1.5H)"), ("kkl_H60_W2.5_W180", "W = 180ξ (3H)"))):
        S, r = series(name), res.get(name)
        if S is None or r is None:
            continue
        osc = r.get("oscillation") or {}
        desc = (f"{r['state']}, λ = {r['wavelength']:.1f}ξ, A = {r['amplitude']:.2f}ξ, v_c = {r['v_c']:.3f}"
                if r["state"] == "oscillating" and r.get("wavelength") else r["state"])
        x0 = 0.5 * r["width"]  # the initial crack's tip (crack length W/2)
        if osc.get("onset_x"):
            desc += f", onset after {osc['onset_x'] - x0:.0f}ξ"
        b.plot(S["xs"] - x0, S["dy"] + 2.5 * n, lw=0.7, color=f"C{n}", label=f"{lab}: {desc}")
    b.plot([], [], " ", label="W = 120ξ (2H, recorded): oscillating, λ = 18.6ξ, A = 0.75ξ, v_c = 0.954, onset after 111ξ")
    b.set(xlabel="crack travel from the initial tip (ξ)", ylabel="δy (ξ), W = 180ξ offset by +2.5ξ",
          title="H = 60ξ, W/Γ0 = 2.5: the strip length W")
    b.legend(fontsize=7.5, loc="upper left")
    fig.tight_layout()
    fig.savefig(HERE / "kkl_s7.png", dpi=110)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
