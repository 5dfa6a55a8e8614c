"""The KKL neo-Hookean runs of results.json as a state diagram: strip height H against load 𝒲/Γ0, one marker
per run (straight, oscillating, tip-split), the onset speed v_c written beside each oscillating run; the runs
at g_δ = 10⁻³ (session 7) as small markers just left of their H, beside the g_δ = 10⁻² run of the same load.

Usage:  .venv/bin/python validation/oscillation/phase_diagram.py   (writes kkl_phase_diagram.png here)
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

HERE = Path(__file__).resolve().parent
STYLE = {"straight": ("o", "none", "tab:blue", "straight to d/H = 4"),
         "oscillating": ("s", "tab:orange", "tab:orange", "oscillating (v_c beside)"),
         "tip-split": ("^", "tab:red", "tab:red", "tip-split"),
         "unfinished": ("D", "none", "0.3", "straight so far, run stopped before d/H = 4 (d/H beside)")}


def main() -> int:
    runs = [r for r in json.loads((HERE / "results.json").read_text())
            if r["energy"] == "neo-hookean" and r["degradation"] == "kkl" and not r.get("kick")
            and r.get("noise", 1e-6) <= 1e-6 and r["g_delta"] in (0.01, 0.001)
            and r.get("mass", "nodal") == "nodal"]  # (the element-mass runs: element_mass_s8.png)
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    seen = set()
    for r in runs:
        state = "unfinished" if r["state"] == "straight" and r["d_over_H"] < 3.9 else r["state"]
        m, fc, ec, lab = STYLE[state]
        small = r["g_delta"] == 0.001
        x = r["height"] - (7.0 if small else 0.0)
        ax.plot(x, r["w_over_gamma0"], m, ms=5 if small else 9, mfc=fc, mec="k" if small else ec, mew=0.8 if small else 1.6,
                label=None if state in seen else lab)
        seen.add(state)
        if state == "unfinished":
            ax.annotate(f"d/H = {r['d_over_H']:.2f}", (x, r["w_over_gamma0"]), xytext=(-12, -16),
                        textcoords="offset points", fontsize=8)
        if r["state"] == "oscillating" and r.get("v_c") and not small and r["width"] == 2 * r["height"]:
            ax.annotate(f"{r['v_c']:.3f}", (x, r["w_over_gamma0"]), xytext=(8, -3),
                        textcoords="offset points", fontsize=8)
    if any(r["g_delta"] == 0.001 for r in runs):
        ax.plot([], [], "o", ms=5, mfc="0.7", mec="k", mew=0.8, label="small, black edge: the same load at g_δ = 10⁻³")
    ax.plot([307, 307], [2.5, 3.0], "*", ms=13, color="k", label="paper (H = 300ξ): 2.5 oscillates, 3.0 oscillates → splits")
    ax.set_xlabel("strip height H (ξ), W = 2H")
    ax.set_ylabel("load W/Γ0 (strip energy density over Γ0)")
    ax.set_xlim(40, 330)
    ax.set_title("KKL neo-Hookean, β = 0.28, Δ = 0.2ξ, g_δ = 10⁻² (small markers: 10⁻³)\ncrack state by strip size and load", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.6, 0.99))
    fig.tight_layout()
    fig.savefig(HERE / "kkl_phase_diagram.png", dpi=120)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
