"""Session-9 figures. Reads series/*.npz and results.json (written by analyze.py).

``kkl_H300_dH4_s9.png`` — the paper's Fig. 1 box (KKL neo-Hookean, H = 300ξ, W = 600ξ, g_δ = 10⁻²): v against d/H,
the lab-frame tip path and the tip-path spectrum over the saturated part, at W/Γ0 = 2.5 (sessions 7–9, to d/H = 4)
and 3.0 (session 8). ``kkl_size_W2.5_s9.png`` — the size question at W/Γ0 = 2.5 (issue 12 item 2): v against d/H
and the lateral tip path δy against travel/H for every recorded KKL 2.5 strip at g_δ = 10⁻² (H = 60ξ with
W = 3H; H = 150, 200, 300ξ with W = 2H).

Usage: python validation/oscillation/figure_s9.py
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from figure_s8 import _state, series

HERE = Path(__file__).resolve().parent


def _cut(S, r):
    """x, y of the path, stopped 5ξ past a fork (after it the tracked tip follows one branch)."""
    x, y = S["x"], S["y"]
    if r and r.get("x_split"):
        keep = x <= r["x_split"] + 5.0
        return x[keep], y[keep]
    return x, y


def h300_figure(res: dict) -> None:
    fig, (a, b, c) = plt.subplots(3, 1, figsize=(9.5, 11.0), gridspec_kw={"height_ratios": [1.0, 1.0, 0.8]})
    for name, lab, col in (("kkl_H300_W2.5", "W/Γ0 = 2.5 (sessions 7–9)", "k"), ("kkl_H300_W3.0", "W/Γ0 = 3.0", "C3")):
        S, r = series(name), res.get(name)
        if S is None:
            continue
        end = f", to d/H = {r['d_over_H']:.2f}" if r else ""
        a.plot(S["d"], S["v"], color=col, lw=1.0, label=f"{lab}: {_state(r)}{end}")
        x, y = _cut(S, r)
        if r and r.get("x_split"):
            b.plot([r["x_split"]], [np.interp(r["x_split"], S["x"], S["y"])], "o", color=col, ms=5)
            lab += f" (fork at x = {r['x_split']:.0f}ξ)"
        b.plot(x, y, color=col, lw=0.7, label=lab)
        if r and r["state"] == "oscillating" and len(S["kk"]):
            lam = 1.0 / np.maximum(S["kk"], 1e-12)
            m = (lam >= 5.0) & (lam <= 60.0)
            c.plot(lam[m], S["spec"][m] / S["spec"][m].max(), color=col, lw=1.0,
                   label=f"{lab}: tip-path spectrum, last 40 % of the travel (peak {lam[m][np.argmax(S['spec'][m])]:.1f}ξ)")
    a.axhline(0.92, color="0.3", ls="--", lw=0.8, label="paper: v_c ≈ 0.92 $c_s$")
    a.set(xlabel="d / H", ylabel="v / $c_s$ (4ξ/$c_s$ centred S–G)", ylim=(0.6, 1.0),
          title="The paper's Fig. 1 box: KKL neo-Hookean, H = 300ξ, W = 600ξ, g_δ = 10⁻², auto Δt")
    a.legend(fontsize=8, loc="lower right")
    b.set(xlabel="x (ξ, lab frame)", ylabel="y_tip (ξ)", title="lab-frame tip path (y stretched)",
          ylim=(-3, 3))
    b.legend(fontsize=8, loc="upper left")
    c.set(xlabel="wavelength (ξ)", ylabel="power (normalised)", xlim=(5, 60),
          title="spectrum of the lateral tip path (5–40ξ band)")
    c.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(HERE / "kkl_H300_dH4_s9.png", dpi=110)


def size_figure(res: dict) -> None:
    runs = (("kkl_H60_W2.5_W180", "H = 60ξ, W = 3H", "C0"), ("kkl_H150_W2.5", "H = 150ξ", "C2"),
            ("kkl_H200_W2.5", "H = 200ξ", "C1"), ("kkl_H300_W2.5", "H = 300ξ", "k"))
    fig, (a, b) = plt.subplots(2, 1, figsize=(9.5, 8.5))
    for k, (name, lab, col) in enumerate(runs):
        S, r = series(name), res.get(name)
        if S is None:
            a.plot([], [], " ", label=f"{lab}: not recorded")
            continue
        a.plot(S["d"], S["v"], color=col, lw=1.0, label=f"{lab}: {_state(r)}")
        x, y = _cut(S, r)
        H = r["height"]
        b.plot((x - x[0]) / H, y - np.median(y[: max(10, len(y) // 10)]) + 4.0 * k, color=col, lw=0.7, label=lab)
        if r and r.get("x_split"):
            b.plot([(r["x_split"] - x[0]) / H], [np.interp(r["x_split"], x, y) - np.median(y[: max(10, len(y) // 10)])
                                                 + 4.0 * k], "o", color=col, ms=5)
    a.axhline(0.92, color="0.3", ls="--", lw=0.8, label="paper (H = 300ξ): v_c ≈ 0.92 $c_s$")
    a.set(xlabel="d / H", ylabel="v / $c_s$ (x-speed of the tip)", ylim=(0.6, 1.03),
          title="KKL neo-Hookean at W/Γ0 = 2.5, g_δ = 10⁻²: the crack by strip size")
    a.legend(fontsize=8, loc="lower right")
    b.set(xlabel="travel / H", ylabel="y_tip − its start (ξ), offset by 4ξ per strip",
          title="lateral tip path (dot: fork; the path stops 5ξ after it)")
    b.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(HERE / "kkl_size_W2.5_s9.png", dpi=110)


def main() -> int:
    res = {r["run"]: r for r in json.loads((HERE / "results.json").read_text())}
    h300_figure(res)
    size_figure(res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
