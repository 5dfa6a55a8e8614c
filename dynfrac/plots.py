"""Figures of a run directory (matplotlib, Agg). Pure functions of saved data.

``run_figures(run_dir)`` writes into ``run_dir/figures``:
  phi_undeformed.png   φ of the last snapshot in the undeformed frame, with the tip path
  strain_deformed.png  the deformed frame coloured by e_strain/μ (paper Fig. 1a)
  velocity.png         v/c_s against d/H (paper Fig. 1f), with c_R of the linear material
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

C_R_LINEAR = 0.9325  # Rayleigh speed / c_s for c_d = 2 c_s


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def node_strain_energy(ux, uy, params, spacing):
    """e_strain/μ at nodes: mean of the (up to four) surrounding elements (edges use the available ones)."""
    from .kernels.pointwise import energy_on
    from .kernels.reference import element_F
    from .model import ENERGIES

    E = energy_on(ENERGIES[params.energy], element_F(ux, uy, spacing), params.j_min)
    pad = np.pad(E, 1, mode="edge")
    return 0.25 * (pad[:-1, :-1] + pad[:-1, 1:] + pad[1:, :-1] + pad[1:, 1:])


def velocity_figure(ts: dict, out: Path, title: str = ""):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    m = np.isfinite(ts["v"])
    ax.plot(ts["d_over_H"][m], ts["v"][m], lw=1.2)
    ax.axhline(C_R_LINEAR, color="k", ls="--", lw=0.8, label="$c_R$ (linear, $c_d = 2c_s$)")
    ax.set_xlabel("$d/H$")
    ax.set_ylabel("$v/c_s$")
    ax.set_ylim(0, 1.05)
    ax.legend(loc="lower right")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def run_figures(run_dir) -> list[Path]:
    """Write the standard figures of a run; returns the paths written."""
    from .io import RunDirectory, open_fields, read_timeseries

    rd = RunDirectory(run_dir)
    cfg = rd.load_config()
    params = cfg.model_params()
    out = []
    plt = _plt()
    ts = read_timeseries(rd.timeseries) if rd.timeseries.is_file() else None
    title = (f"{params.energy}, {params.degradation}, $\\mathcal{{W}}/\\Gamma_0$ = "
             f"{cfg.loading.w_over_gamma0 if cfg.loading.w_over_gamma0 else float('nan'):.3g}")
    if ts is not None and len(ts["step"]) > 1:
        p = rd.figures / "velocity.png"
        velocity_figure(ts, p, title)
        out.append(p)
    if rd.fields.exists():
        ds = open_fields(rd.fields)
        if ds.sizes.get("time", 0) > 0:
            last = ds.isel(time=-1)
            phi = last["phi"].values
            ux, uy = last["ux"].values.astype(float), last["uy"].values.astype(float)
            x = last["x"].values + float(last["x_offset"].values)
            y = last["y"].values
            fig, ax = plt.subplots(figsize=(8, 8 * (y[-1] - y[0]) / max(x[-1] - x[0], 1e-9) + 1))
            im = ax.pcolormesh(x, y, phi, shading="auto", cmap="gray", vmin=0, vmax=1)
            if ts is not None:
                ax.plot(ts["x_tip"], ts["y_tip"], "r-", lw=0.8, label="tip path")
                ax.legend(loc="upper left")
            ax.set_aspect("equal")
            ax.set_xlabel("$x/\\xi$")
            ax.set_ylabel("$y/\\xi$")
            ax.set_title(f"φ (undeformed frame), t = {float(last['time']):.1f}")
            fig.colorbar(im, ax=ax, shrink=0.6)
            fig.tight_layout()
            p = rd.figures / "phi_undeformed.png"
            fig.savefig(p, dpi=120)
            plt.close(fig)
            out.append(p)

            e = node_strain_energy(ux, uy, params, cfg.grid.spacing)
            X, Y = np.meshgrid(x, y)
            e = np.where(phi < 0.5, np.nan, e)
            fig, ax = plt.subplots(figsize=(8, 8 * (y[-1] - y[0]) / max(x[-1] - x[0], 1e-9) + 1))
            im = ax.pcolormesh(X + ux, Y + uy, e, shading="gouraud", cmap="viridis")
            ax.set_aspect("equal")
            ax.set_xlabel("$(x + u_x)/\\xi$")
            ax.set_ylabel("$(y + u_y)/\\xi$")
            ax.set_title("$e_{strain}/\\mu$ (deformed frame; broken φ<½ blank)")
            fig.colorbar(im, ax=ax, shrink=0.6)
            fig.tight_layout()
            p = rd.figures / "strain_deformed.png"
            fig.savefig(p, dpi=120)
            plt.close(fig)
            out.append(p)
    return out
