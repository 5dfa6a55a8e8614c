"""Session-8 figures. Reads series/*.npz and results.json (written by analyze.py).

``element_mass_s8.png`` — the element-consistent mass (model.mass = "element") on the loads that tip-split with
the nodal mass: the lateral tip path δy against x for ℓ = 0 (H = 60ξ at W/Γ0 = 1.6 and H = 100ξ at 1.4, g_δ = 10⁻⁴)
and KKL (H = 100ξ at 2.5, g_δ = 10⁻³, beside the nodal g_δ = 10⁻³ run), with the split positions of the nodal
runs marked. ``kkl_H300_s8.png`` — the paper's Fig. 1 box (KKL neo-Hookean, H = 300ξ, W = 600ξ): v against d/H
and the lab-frame tip path at W/Γ0 = 2.5 (session 7) and 3.0 (session 8).

Usage: python validation/oscillation/figure_s8.py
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


def _state(r) -> str:
    if r is None:
        return "?"
    s = r["state"]
    if s == "tip-split" and r.get("x_split"):
        return f"tip-split at x = {r['x_split']:.0f}ξ"
    if s == "oscillating" and r.get("wavelength"):
        return f"oscillating, λ = {r['wavelength']:.1f}ξ, A = {r['amplitude']:.2f}ξ, v_c = {r['v_c']:.3f}"
    return s


def element_figure(res: dict) -> None:
    panels = (
        ("ℓ = 0 (linear, modified), H = W = 60ξ, W/Γ0 = 1.6",
         [("ell0_H60_W1.6_el1e-4", "element, g_δ = 10⁻⁴, Δt = 1.42·10⁻²", "C0"),
          ("ell0_H60_W1.6_el1e-4_dt3.6e-3", "element, g_δ = 10⁻⁴, Δt = 3.56·10⁻³", "C2")],
         [("ell0_H60_W1.6", "nodal, g_δ = 10⁻²"), ("ell0_H60_W1.6_gd1e-3", "nodal, g_δ = 10⁻³")]),
        ("ℓ = 0 (linear, modified), H = W = 100ξ, W/Γ0 = 1.4",
         [("ell0_H100_W1.4_el1e-4", "element, g_δ = 10⁻⁴, Δt = 1.42·10⁻²", "C0")],
         [("ell0_H100_W1.4", "nodal, g_δ = 10⁻²"), ("ell0_H100_W1.4_gd1e-3", "nodal, g_δ = 10⁻³")]),
        ("KKL neo-Hookean, H = 60ξ, W = 120ξ, W/Γ0 = 2.5 (Δt = 2.16·10⁻³ both)",
         [("kkl_H60_W2.5_el1e-3_dt2.16e-3", "element, g_δ = 10⁻³", "C0"),
          ("kkl_H60_W2.5_gd1e-3", "nodal, g_δ = 10⁻³", "C3")],
         []),
    )
    fig, axes = plt.subplots(len(panels), 1, figsize=(9.5, 9.5))
    for ax, (title, runs, marks) in zip(axes, panels):
        for name, lab, col in runs:
            S, r = series(name), res.get(name)
            if S is None:
                ax.plot([], [], " ", label=f"{lab}: not recorded")
                continue
            x, y = S["x"], S["y"]
            if r and r.get("x_split"):  # after the fork the tracked tip flips between the branches: stop 5ξ on
                keep = x <= r["x_split"] + 5.0
                x, y = x[keep], y[keep]
                ax.plot([r["x_split"]], [np.interp(r["x_split"], S["x"], S["y"])], "o", color=col, ms=4)
            ax.plot(x, y, lw=0.8, color=col, label=f"{lab}: {_state(r)}")
        for k, (name, lab) in enumerate(marks):
            r = res.get(name)
            if r and r.get("x_split"):
                ax.axvline(r["x_split"], color="0.4", ls=("--", ":")[k % 2], lw=0.9,
                           label=f"{lab}: split at x = {r['x_split']:.0f}ξ (no series kept)")
        ax.set(xlabel="x (ξ, lab frame)", ylabel="y_tip (ξ)", title=title)
        ax.set_ylim(-3, 3)
        ax.legend(fontsize=7.5, loc="upper left")
    fig.tight_layout()
    fig.savefig(HERE / "element_mass_s8.png", dpi=110)


def h300_figure(res: dict) -> None:
    fig, (a, b) = plt.subplots(2, 1, figsize=(9.5, 8.0))
    for name, lab, col in (("kkl_H300_W2.5", "W/Γ0 = 2.5 (sessions 7–8)", "k"), ("kkl_H300_W3.0", "W/Γ0 = 3.0", "C3")):
        S, r = series(name), res.get(name)
        if S is None:
            continue
        end = f", to d/H = {r['d_over_H']:.2f}" if r else ""
        a.plot(S["d"], S["v"], color=col, lw=1.2, label=f"{lab}: {_state(r)}{end}")
        x, y = S["x"], S["y"]
        if r and r.get("x_split"):  # the tracked tip follows one branch after the fork: stop 5ξ on, mark the fork
            keep = x <= r["x_split"] + 5.0
            x, y = x[keep], y[keep]
            b.plot([r["x_split"]], [np.interp(r["x_split"], S["x"], S["y"])], "o", color=col, ms=5)
            lab += f" (fork at x = {r['x_split']:.0f}ξ; branches at ±13ξ 30ξ later)"
        b.plot(x, y, color=col, lw=0.8, label=lab)
    a.axhline(0.92, color="0.3", ls="--", lw=0.8, label="paper: v_c ≈ 0.92 $c_s$")
    a.set(xlabel="d / H", ylabel="v / $c_s$ (4ξ/$c_s$ centred S–G)", ylim=(0.6, 1.0),
          title="The paper's Fig. 1 box: KKL neo-Hookean, H = 300ξ, W = 600ξ, g_δ = 10⁻², auto Δt")
    a.legend(fontsize=8, loc="lower right")
    b.set(xlabel="x (ξ, lab frame)", ylabel="y_tip (ξ)", title="lab-frame tip path", ylim=(-3, 3))
    b.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(HERE / "kkl_H300_s8.png", dpi=110)


def main() -> int:
    res = {r["run"]: r for r in json.loads((HERE / "results.json").read_text())}
    element_figure(res)
    h300_figure(res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
