"""Session-10 figure: the paper's Fig. 5c box at ℓ = 0 (linear energy, modified degradation, W = H = 200ξ).

``ell0_H200_loads_s10.png`` — (a) v/c_s against d/H for every recorded load of the box (g_δ = 10⁻² unless the
legend says otherwise), the fork of each tip-split marked by an arrow, as in the paper's Fig. 5c; (b) the lateral
tip path δy (the path less its running median) against d/H, offset per run; (c) its envelope (5–40ξ band) on a
log scale: where a lateral oscillation grows and whether it saturates.

Reads series/*.npz and results.json (written by analyze.py). Usage: python validation/oscillation/figure_s10.py
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from figure_s8 import series

HERE = Path(__file__).resolve().parent

RUNS = (  # (run, label, colour)
    ("ell0_H200_W1.28", "W/Γ0 = 1.28", "C0"),
    ("ell0_H200_W1.30", "1.30", "C2"),
    ("ell0_H200_W1.32_d6", "1.32", "C1"),
    ("ell0_H200_W1.32_gd1e-3", "1.32, g_δ = 10⁻³", "C4"),
    ("ell0_H200_W1.36", "1.36", "C3"),
)


def _state(r) -> str:
    if r is None:
        return ""
    if r["state"] == "tip-split" and r.get("x_split"):
        if r.get("wavelength") and r.get("amplitude"):  # measured by hand before the split (results.json)
            return (f"oscillates (λ = {r['wavelength']:.1f}ξ, A ≈ {r['amplitude']:.1f}ξ), "
                    f"then tip-split at x = {r['x_split']:.0f}ξ")
        return f"tip-split at x = {r['x_split']:.0f}ξ"
    if r["state"] == "oscillating" and r.get("wavelength"):
        return f"oscillating, λ = {r['wavelength']:.1f}ξ, A = {r['amplitude']:.2f}ξ"
    if r.get("status") not in (None, "finished"):
        return f"{r['state']} (stopped at d/H = {r['d_over_H']:.1f}: {r['status']})"
    return r["state"]


def loads_figure(res: dict) -> Path:
    fig, (a, b, c) = plt.subplots(3, 1, figsize=(9.0, 12.0), gridspec_kw={"height_ratios": [1.0, 1.1, 0.9]})
    k = 0
    for name, lab, col in RUNS:
        S, r = series(name), res.get(name)
        if S is None or r is None:
            continue
        H = r["height"]
        x0 = S["x"][0]
        d = S["d"]
        keep = S["x"] <= r["x_split"] + 5.0 if r.get("x_split") else np.ones(d.size, bool)
        a.plot(d[keep], S["v"][keep], color=col, lw=1.2, label=f"{lab}: {_state(r)}")
        if r.get("x_split"):  # the fork: an arrow down onto the curve from above the plateau
            ds = (r["x_split"] - x0) / H
            a.annotate("", xy=(ds, 0.905), xytext=(ds, 0.94),
                       arrowprops=dict(arrowstyle="-|>", color=col, lw=1.8, mutation_scale=14))
        ds_path = (S["xs"] - x0) / H
        b.plot(ds_path, S["dy"] + 1.0 * k, color=col, lw=0.8)
        b.text(0.02, 1.0 * k + 0.25, lab, color=col, fontsize=8, transform=b.get_yaxis_transform())
        cc = (S["centres"] - x0) / H
        c.semilogy(cc, np.maximum(S["amps"], 1e-6), "o-", color=col, ms=3, lw=1.0, label=lab)
        k += 1
    a.axhline(0.9325, color="0.5", ls=":", lw=1.0)
    a.text(0.01, 0.9365, "c_R = 0.9325 c_s (c_d = 2c_s)", color="0.4", fontsize=8, transform=a.get_yaxis_transform())
    a.set_xlabel("d/H (crack travel / strip height)")
    a.set_ylabel("v/c_s (Savitzky–Golay, 4 ξ/c_s window)")
    a.set_ylim(0.6, 0.95)
    a.set_xlim(left=0.0)
    a.legend(fontsize=8, loc="lower right")
    a.set_title("ℓ = 0 (linear energy), modified degradation, W = H = 200ξ, β = 0.28, e_c = 0.1\n"
                "(arrows: the fork of a tip-split; paper Fig. 5c: 1.13 straight, 1.16 oscillates, 1.18 splits)",
                fontsize=9)
    b.set_xlabel("d/H")
    b.set_ylabel("δy = y_tip − running median (ξ), offset 1ξ per run")
    b.set_xlim(left=0.0)
    b.set_title("lateral tip path (each run cut 5ξ before its fork)", fontsize=9)
    c.set_xlabel("d/H")
    c.set_ylabel("envelope of δy, 5–40ξ band (ξ)")
    c.set_xlim(left=0.0)
    c.legend(fontsize=8, loc="upper left")
    c.set_title("lateral envelope (20ξ windows): growing without saturation before the g_δ = 10⁻² splits, "
                "saturating near 0.7ξ at g_δ = 10⁻³", fontsize=9)
    fig.tight_layout()
    out = HERE / "ell0_H200_loads_s10.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main() -> int:
    res = {r["run"]: r for r in json.loads((HERE / "results.json").read_text())}
    print(loads_figure(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
