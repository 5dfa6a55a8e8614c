"""Session-11 figure: the paper's Fig. 5c–d box at ℓ = 0 (linear energy, modified degradation, W = H = 200ξ),
g_δ = 10⁻³ against 10⁻².

``ell0_H200_gd1e-3_s11.png`` — (a) v/c_s against d/H, g_δ = 10⁻³ bold, 10⁻² thin, each fork marked by an arrow
(paper Fig. 5c); (b) the lateral tip path δy (the path less its 60ξ running median), offset per run; (c) its
envelope (5–40ξ band, 20ξ windows) on a log scale: where the lateral mode grows and whether it saturates;
(d) the amplitude against W/Γ0 (paper Fig. 5d): a straight run at its late envelope, a split run at the
largest envelope before its fork (filled where the split came from a saturated oscillation,
``analyze.split_episode``), an oscillating run at its saturated amplitude.

Reads series/*.npz and results.json (written by analyze.py). Usage: python validation/oscillation/figure_s11.py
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

RUNS = (  # (run, g_δ label, colour by load)
    ("ell0_H200_W1.28", 1e-2, "C0"),
    ("ell0_H200_W1.30", 1e-2, "C2"),
    ("ell0_H200_W1.32_d6", 1e-2, "C1"),
    ("ell0_H200_W1.28_gd1e-3", 1e-3, "C0"),
    ("ell0_H200_W1.30_gd1e-3", 1e-3, "C2"),
    ("ell0_H200_W1.32_gd1e-3", 1e-3, "C1"),
)


def _state(r) -> str:
    if "split" in r["state"] and r.get("x_split"):
        ep = r.get("pre_split_oscillation") or {}
        if r.get("split_from") == "oscillation":
            return (f"oscillates (λ = {r['wavelength']:.1f}ξ, A = {r['amplitude']:.2f}ξ, onset v = {r['v_c']:.3f}), "
                    f"splits at x = {r['x_split']:.0f}ξ")
        if ep.get("amplitude_max"):
            return f"grows to {ep['amplitude_max']:.2f}ξ, splits at x = {r['x_split']:.0f}ξ"
        return f"splits at x = {r['x_split']:.0f}ξ"
    if r["state"] == "oscillating" and r.get("wavelength"):
        return f"oscillating, λ = {r['wavelength']:.1f}ξ, A = {r['amplitude']:.2f}ξ"
    extra = "" if r.get("status") == "finished" else f", stopped by {r.get('status')}"
    return f"{r['state']} to d/H = {r['d_over_H']:.1f}{extra}"


def _amplitude(r) -> float:
    if "split" in r["state"]:
        ep = r.get("pre_split_oscillation") or {}
        if r.get("split_from") == "oscillation":
            return ep["amplitude_plateau"]
        return ep.get("amplitude_max") or r["path_amplitude_late"]
    return r["amplitude"] if r.get("amplitude") else r["path_amplitude_late"]


def figure(res: dict) -> Path:
    fig = plt.figure(figsize=(10.0, 14.0))
    gs = fig.add_gridspec(4, 1, height_ratios=[1.0, 1.1, 0.9, 0.8])
    a, b, c, e = (fig.add_subplot(gs[i]) for i in range(4))
    k = 0
    shown = []
    for name, gd, col in RUNS:
        S, r = series(name), res.get(name)
        if S is None or r is None:
            continue
        shown.append(r)
        H = r["height"]
        x0 = S["x"][0]
        bold = gd < 5e-3
        lw, ls = (1.6, "-") if bold else (0.8, "--")
        lab = f"W/Γ0 = {r['w_over_gamma0']:.2f}, g_δ = {gd:g}: {_state(r)}"
        keep = S["x"] <= r["x_split"] + 5.0 if r.get("x_split") else np.ones(S["d"].size, bool)
        a.plot(S["d"][keep], S["v"][keep], color=col, lw=lw, ls=ls, label=lab)
        if r.get("x_split"):
            ds = (r["x_split"] - x0) / H
            a.annotate("", xy=(ds, 0.905), xytext=(ds, 0.94),
                       arrowprops=dict(arrowstyle="-|>", color=col, lw=1.8 if bold else 1.0, mutation_scale=14))
        dpath = (S["xs"] - x0) / H
        b.plot(dpath, S["dy"] + 1.0 * k, color=col, lw=0.8 if bold else 0.5, ls=ls)
        b.text(0.005, 1.0 * k + 0.25, f"{r['w_over_gamma0']:.2f}, g_δ = {gd:g}", color=col, fontsize=8,
               transform=b.get_yaxis_transform())
        c.semilogy((S["centres"] - x0) / H, np.maximum(S["amps"], 1e-6), "o" + ls, color=col, ms=3 if bold else 2,
                   lw=lw * 0.7, label=f"{r['w_over_gamma0']:.2f}, g_δ = {gd:g}")
        k += 1
    a.axhline(0.9325, color="0.5", ls=":", lw=1.0)
    a.text(0.01, 0.9365, "c_R = 0.9325 c_s", color="0.4", fontsize=8, transform=a.get_yaxis_transform())
    a.set(xlabel="d/H (crack travel / strip height)", ylabel="v/c_s (Savitzky–Golay, 4 ξ/c_s window)",
          ylim=(0.6, 0.96), xlim=(0.0, None))
    a.legend(fontsize=7.5, loc="lower right")
    a.set_title("ℓ = 0 (linear energy), modified degradation, W = H = 200ξ, β = 0.28, e_c = 0.1; "
                "solid g_δ = 10⁻³, dashed 10⁻²\n(arrows: forks; paper Fig. 5c: 1.13 straight, 1.16 oscillates, "
                "1.18 tip-splits)", fontsize=9)
    b.set(xlabel="d/H", ylabel="δy = y_tip − running median (ξ), offset 1ξ per run", xlim=(0.0, None))
    b.set_title("lateral tip path (each run cut 5ξ before its fork)", fontsize=9)
    c.set(xlabel="d/H", ylabel="envelope of δy, 5–40ξ band (ξ)", xlim=(0.0, None))
    c.legend(fontsize=7.5, loc="upper left", ncol=2)
    c.set_title("lateral envelope (20ξ windows)", fontsize=9)
    for gd, mk in ((1e-2, "s"), (1e-3, "o")):
        rs = sorted([r for r in shown if abs(r["g_delta"] - gd) < 1e-12], key=lambda r: r["w_over_gamma0"])
        if not rs:
            continue
        w = [r["w_over_gamma0"] for r in rs]
        amp = [_amplitude(r) for r in rs]
        e.semilogy(w, amp, "-", color="0.6", lw=0.8)
        for r, wi, ai in zip(rs, w, amp):
            filled = r.get("split_from") == "oscillation" or r["state"] in ("oscillating", "straight")
            col = {"straight": "C0", "oscillating": "C2"}.get(r["state"], "C3")
            e.semilogy([wi], [ai], mk, color=col, ms=8, mfc=col if filled else "none")
    from matplotlib.lines import Line2D
    e.legend(handles=[Line2D([], [], marker="o", ls="", color="k", mfc="none", label="g_δ = 10⁻³"),
                      Line2D([], [], marker="s", ls="", color="k", mfc="none", label="g_δ = 10⁻²"),
                      Line2D([], [], marker="o", ls="", color="C0", label="straight (late envelope)"),
                      Line2D([], [], marker="o", ls="", color="C3", mfc="none",
                             label="tip-split from a growing deviation (largest envelope before the fork)"),
                      Line2D([], [], marker="o", ls="", color="C3",
                             label="tip-split from a saturated oscillation (plateau amplitude)"),
                      Line2D([], [], marker="o", ls="", color="C2", label="oscillating (saturated amplitude)")],
             fontsize=7.5, loc="lower right")
    e.set(xlabel="W/Γ0", ylabel="A/ξ", title="amplitude against load (paper Fig. 5d: A rises continuously from 0 "
          "at ℓ = 0 between 1.13 and 1.16)")
    e.title.set_fontsize(9)
    fig.tight_layout()
    out = HERE / "ell0_H200_gd1e-3_s11.png"
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def main() -> int:
    res = {r["run"]: r for r in json.loads((HERE / "results.json").read_text())}
    print(figure(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
