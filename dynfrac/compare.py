"""Runs side by side: ``dynfrac compare RUN RUN… [--out PATH]``.

One figure, three panels, one colour per run:

- the tip paths y(x) in the lab frame (time series x_tip, y_tip; the treadmill's shift included);
- v/c_s against d/H (rows whose 1 ξ/c_s speed window is not full are blank, and left out);
- Γ(v)/Γ0: a centred-crack run's J-integral curve (binned by speed, as the studies draw it); a strip
  run's steady state, one point (median v over the last quarter of the run, Γ = 𝒲 by the energy
  balance of the strip).

Legend labels name only the configuration keys that differ between the runs, with human names
(e.g. "𝒲/Γ0 = 1.16, g_δ = 0.001", drawn with mathtext: DejaVu Sans has no 𝒲); keys resolved
from others (time.dt, time.phi_substeps "auto", setup.crack_length) and output / run-control
keys are named only when nothing else differs.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["compare_runs", "legend_labels", "human_key"]

#: mathtext / plain names of configuration keys in legends (others: the key itself)
HUMAN = {
    "loading.w_over_gamma0": (r"$\mathcal{W}/\Gamma_0$", ""),
    "loading.delta_y": (r"$\delta_y$", "ξ"),
    "model.g_delta": (r"$g_\delta$", ""),
    "model.beta": (r"$\beta$", ""),
    "model.e_c": (r"$e_c$", ""),
    "model.gamma0": (r"$\Gamma_0$", ""),
    "model.j_min": (r"$J_{\min}$", ""),
    "model.energy": ("energy", ""),
    "model.degradation": ("degradation", ""),
    "model.kinetic": ("f(φ)", ""),
    "model.mass": ("mass", ""),
    "grid.height": ("H", "ξ"),
    "grid.width": ("W", "ξ"),
    "grid.spacing": (r"$\Delta$", "ξ"),
    "time.dt": (r"$\Delta t$", ""),
    "time.phi_substeps": ("φ sub-steps", ""),
    "damping.eta": (r"$\eta$", ""),
    "setup.noise": ("noise", "ξ"),
    "setup.seed": ("seed", ""),
    "setup.kind": ("setup", ""),
    "run.dtype": ("dtype", ""),
    "run.backend": ("backend", ""),
}
#: keys that follow from others or do not change the physics: in labels only when nothing else differs
SECONDARY_PREFIXES = ("time.dt", "time.phi_substeps", "setup.crack_length", "output.", "run.")


def human_key(key: str) -> tuple[str, str]:
    """(name, unit) of a dotted configuration key for a legend."""
    return HUMAN.get(key, (key.split(".", 1)[-1], ""))


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3g}"
    return "–" if v is None else str(v)


def legend_labels(configs, names=None) -> list[str]:
    """One label per configuration: "name = value" for each key whose value differs between them."""
    from .config import config_to_dict

    flats = [{f"{s}.{k}": v for s, t in config_to_dict(c).items() for k, v in t.items()} for c in configs]
    keys = [k for k in flats[0] if any(f.get(k) != flats[0].get(k) for f in flats[1:])]
    keys += [k for f in flats[1:] for k in f if k not in flats[0] and k not in keys]
    main = [k for k in keys if not k.startswith(SECONDARY_PREFIXES)]
    order = list(HUMAN)  # the load first, then the model, the grid, …
    shown = sorted(main or keys, key=lambda k: order.index(k) if k in order else len(order))
    labels = []
    for i, f in enumerate(flats):
        parts = []
        for k in shown:
            name, unit = human_key(k)
            parts.append(f"{name} = {_fmt(f.get(k))}{unit if f.get(k) is not None else ''}")
        labels.append(", ".join(parts) if parts else (names[i] if names else f"run {i + 1}"))
    if len(set(labels)) < len(labels) and names:  # identical configurations: tell them apart by directory
        labels = [f"{lab} ({n})" if lab else n for lab, n in zip(labels, names)]
    return labels


def _steady_point(ts: dict, w_over_gamma0: float | None):
    v = np.asarray(ts.get("v", []), float)
    m = np.isfinite(v)
    if not m.any() or not w_over_gamma0:
        return None
    tail = v[m][-max(1, m.sum() // 4):]
    return float(np.median(tail)), float(w_over_gamma0)


def compare_runs(runs, out: str | Path | None = None) -> Path:
    """Draw the comparison figure of the run directories ``runs``; returns the PNG's path (default
    ``compare.png`` in the current directory)."""
    from .io import RunDirectory, read_timeseries
    from .plots import _plt
    from .setups import setup_class

    runs = [Path(r) for r in runs]
    if not runs:
        raise ValueError("compare: give at least one run directory")
    rds = [RunDirectory(r) for r in runs]
    cfgs = [rd.load_config() for rd in rds]
    labels = legend_labels(cfgs, [r.name for r in runs])
    series = [read_timeseries(rd.timeseries) if rd.timeseries.is_file() else {} for rd in rds]

    plt = _plt()
    fig = plt.figure(figsize=(12, 8.2))
    gs = fig.add_gridspec(2, 2, height_ratios=[1, 1.15])
    ax_path = fig.add_subplot(gs[0, :])
    ax_v = fig.add_subplot(gs[1, 0])
    ax_g = fig.add_subplot(gs[1, 1])
    edges = np.linspace(0.0, 1.0, 21)
    any_gamma = False
    for k, (run, cfg, ts, label) in enumerate(zip(runs, cfgs, series, labels)):
        colour = f"C{k % 10}"
        if ts and len(ts.get("step", [])):
            ax_path.plot(ts["x_tip"], ts["y_tip"], "-", color=colour, lw=1.0, label=label)
            v = np.asarray(ts["v"], float)
            m = np.isfinite(v) & np.isfinite(np.asarray(ts["d_over_H"], float))
            ax_v.plot(np.asarray(ts["d_over_H"], float)[m], v[m], "-", color=colour, lw=1.0, label=label)
        curve = None
        if setup_class(cfg.setup.kind).measures_gamma:  # the run wrote the J / Γ columns
            try:
                from .studies.figures import _gamma_curve

                curve = _gamma_curve(run, edges)
            except Exception:  # noqa: BLE001 - no Γ for this run
                curve = None
        if curve is not None and len(curve[0]):
            ax_g.plot(curve[0], curve[1], "o-", color=colour, ms=4, label=label)
            any_gamma = True
        elif ts:
            pt = _steady_point(ts, cfg.loading.w_over_gamma0)
            if pt is not None:
                ax_g.plot([pt[0]], [pt[1]], "s", color=colour, ms=7, label=label)
                any_gamma = True
    ax_path.set(xlabel="x_tip/ξ (lab frame)", ylabel="y_tip/ξ", title="tip paths")
    ys = [np.abs(np.asarray(ts["y_tip"], float)) for ts in series if ts and len(ts.get("step", []))]
    ymax = max((float(np.nanmax(y)) for y in ys if np.isfinite(y).any()), default=0.0)
    span = max(1.0, 1.15 * ymax)  # at least ±1ξ: a straight crack looks straight, not like 1e-5ξ of noise
    ax_path.set_ylim(-span, span)
    ax_path.ticklabel_format(axis="y", useOffset=False, style="plain")
    ax_g.margins(0.15)
    ax_v.set(xlabel="d/H (crack advance / strip height)", ylabel="v/c_s",
             title="tip speed (1 ξ/c_s window)")
    ax_v.set_ylim(bottom=0.0)
    ax_g.set(xlabel="v/c_s", ylabel=r"$\Gamma/\Gamma_0$",
             title=r"$\Gamma(v)$: centred runs, J-integral; strip runs (■), steady state $\Gamma = \mathcal{W}$")
    ax_g.title.set_fontsize(9)
    if not any_gamma:
        ax_g.text(0.5, 0.5, "no Γ(v) data in these runs", ha="center", va="center", transform=ax_g.transAxes)
    for ax in (ax_path, ax_v, ax_g):
        ax.grid(alpha=0.3)
    handles, labs = ax_path.get_legend_handles_labels()
    if handles:
        ncol = 1 if len(handles) <= 4 or max(len(s) for s in labs) > 40 else 2
        fig.legend(handles, labs, loc="upper center", ncol=ncol, fontsize=9, frameon=False,
                   bbox_to_anchor=(0.5, 1.0))
    top = 1.0 - 0.03 * (int(np.ceil(len(handles) / (ncol if handles else 1))) + 0.3) if handles else 0.97
    fig.tight_layout(rect=(0, 0, 1, top))
    out = Path(out) if out is not None else Path("compare.png")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
