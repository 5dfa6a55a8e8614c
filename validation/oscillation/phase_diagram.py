"""The KKL neo-Hookean runs of results.json as a state diagram: strip height H against load 𝒲/Γ0, one marker
per run (straight, oscillating, tip-split), the onset speed v_c written beside each oscillating run.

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
         "tip-split": ("^", "tab:red", "tab:red", "tip-split")}


def main() -> int:
    runs = [r for r in json.loads((HERE / "results.json").read_text())
            if r["energy"] == "neo-hookean" and r["degradation"] == "kkl" and not r.get("kick")
            and r.get("noise", 1e-6) <= 1e-6 and r["g_delta"] == 0.01]
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    seen = set()
    for r in runs:
        m, fc, ec, lab = STYLE[r["state"]]
        ax.plot(r["height"], r["w_over_gamma0"], m, ms=9, mfc=fc, mec=ec, mew=1.6,
                label=None if r["state"] in seen else lab)
        seen.add(r["state"])
        if r["state"] == "oscillating" and r.get("v_c"):
            ax.annotate(f"{r['v_c']:.3f}", (r["height"], r["w_over_gamma0"]), xytext=(8, -3),
                        textcoords="offset points", fontsize=8)
    ax.plot([300, 300], [2.5, 3.0], "*", ms=13, color="k", label="paper (H = 300ξ): 2.5 oscillates, 3.0 oscillates → splits")
    ax.set_xlabel("strip height H (ξ), W = 2H")
    ax.set_ylabel("load W/Γ0 (strip energy density over Γ0)")
    ax.set_xlim(40, 320)
    ax.set_title("KKL neo-Hookean, β = 0.28, g_δ = 10⁻², Δ = 0.2ξ: crack state by size and load", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(HERE / "kkl_phase_diagram.png", dpi=120)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
