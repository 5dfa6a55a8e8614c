"""The figures of the paper's studies, drawn from a sweep's results Dataset (matplotlib, Agg, through
``dynfrac.plots._plt`` and ``_save``).

``STUDIES`` maps a study name (what a sweep file's ``sweep.plot`` names) to its :class:`Study`: the
paper figure it redraws and its ``plot(ds, out_png)``; ``plot_study(ds, png)`` draws the one the
dataset names (its ``plot`` attribute). The preset sweeps that feed them: ``dynfrac.studies.presets``.

Each figure is a pure function of the results Dataset (``dynfrac.studies.open_results``); the Γ(v)
figure also reads the points' time series (through ``ds.attrs["out_dir"]``, which ``open_results`` sets).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..plots import _plt, _save

__all__ = ["STUDIES", "Study", "plot_study", "plot_phase_diagram", "plot_vc_gdelta", "plot_lambda_ell",
           "plot_amplitude_load", "plot_gamma_v"]

STATE_STYLE = {  # state → (marker, colour, label)
    "straight": ("D", "tab:blue", "straight"),
    "oscillatory": ("o", "tab:green", "oscillatory"),
    "tip-split": ("s", "gold", "tip-split (from straight)"),
    "tip-split-after-oscillation": ("s", "saddlebrown", "tip-split (after oscillation)"),
    "_unclassified": (".", "0.5", "ran, not classified"),
    "_failed": ("x", "black", "failed"),
    "_pending": ("+", "0.6", "not finished"),
}


# --------------------------------------------------------------------------- figure helpers
def _frame(ds):
    """One row per point: coordinates and variables (pandas DataFrame)."""
    df = ds.to_dataframe().reset_index()
    for c in ("status", "state", "run_dir", "reason", "error"):
        if c in df:
            df[c] = df[c].astype(object).where(df[c].notna(), "").astype(str)
    return df


def _axes_keys(ds) -> list[str]:
    try:
        return list(json.loads(ds.attrs.get("axes", "[]")))
    except ValueError:
        return [d for d in ds.dims if d != "point"]


def _category(row) -> str:
    st = row.get("status", "")
    if st in ("invalid", "error", "non-finite", "runaway"):
        return "_failed"
    state = row.get("state", "")
    if state in STATE_STYLE:
        return state
    if st in ("finished",):
        return "_unclassified"
    return "_pending"


#: what a reader calls a configuration key (legends, axis labels); unknown keys fall back to the key name
HUMAN_NAMES = {
    "loading.w_over_gamma0": "W/Γ0", "loading.delta_y": "δ_y/ξ", "model.g_delta": "g_δ", "model.beta": "β",
    "model.e_c": "e_c/μ", "model.gamma0": "Γ0/μξ", "model.energy": "energy", "model.degradation": "degradation",
    "model.kinetic": "kinetic f", "model.mass": "mass", "grid.height": "H/ξ", "grid.width": "W/ξ", "grid.spacing": "Δ/ξ",
    "time.dt": "Δt", "run.dtype": "precision", "setup.noise": "noise/ξ", "damping.eta": "η",
}


def _short(key: str) -> str:
    return HUMAN_NAMES.get(key, key.split(".", 1)[-1])


def _pick(keys, *candidates):
    for c in candidates:
        if c in keys:
            return c
    return None


def _groups(df, keys, ds=None):
    """[(label, sub-DataFrame)] grouped by ``keys`` (one group when empty); the label also shows the
    keys linked to them (``ds.attrs["linked"]``), e.g. "beta = 2.8 (w_over_gamma0 = 3.8)"."""
    if not keys:
        return [("", df)]
    linked = []
    if ds is not None:
        try:
            linked = [k for k, leader in json.loads(ds.attrs.get("linked", "{}")).items() if leader in keys and k in df]
        except ValueError:
            linked = []
    out = []
    for vals, sub in df.groupby(keys, sort=True):
        vals = vals if isinstance(vals, tuple) else (vals,)
        label = ", ".join(f"{_short(k)} = {_fmtv(v)}" for k, v in zip(keys, vals))
        if linked:
            label += " (" + ", ".join(f"{_short(k)} = {_fmtv(sub[k].iloc[0])}" for k in linked) + ")"
        out.append((label, sub))
    return out


def _fmtv(v) -> str:
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.4g}"
    return str(v)


def _finish(fig, out_png) -> Path:
    """Save a study figure: ``dynfrac.plots._save`` at 120 dpi, with matplotlib's Software stamp."""
    return _save(fig, out_png, dpi=120, software_stamp=True)


def _scatter(ax, x, y, marker, colour, edge, **kw):
    """scatter with an edge colour only for filled markers (matplotlib ignores it, with a warning, otherwise)."""
    if marker in ("x", "+", ".", "1", "2", "3", "4", "|", "_"):
        kw.pop("linewidths", None)
        return ax.scatter(x, y, marker=marker, c=colour, **kw)
    return ax.scatter(x, y, marker=marker, c=colour, edgecolors=edge, **kw)


def _legend_states(ax, cats):
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], linestyle="", marker=STATE_STYLE[c][0], color=STATE_STYLE[c][1], markersize=8,
                      label=STATE_STYLE[c][2]) for c in STATE_STYLE if c in cats]
    if handles:
        ax.legend(handles=handles, fontsize=8, loc="best")


# --------------------------------------------------------------------------- the figures
def plot_phase_diagram(ds, out_png) -> Path:
    """Crack-state map in the (Γ0/μξ, 𝒲/Γ0) plane (paper Fig. 7a/b): one marker per point."""
    plt = _plt()
    df = _frame(ds)
    keys = _axes_keys(ds)
    y = _pick(keys, "loading.w_over_gamma0", "loading.delta_y") or keys[-1]
    x = _pick(keys, "model.gamma0", "model.e_c") or next((k for k in keys if k != y), None)
    rest = [k for k in keys if k not in (x, y)]
    groups = _groups(df, rest, ds)
    fig, axs = plt.subplots(1, len(groups), figsize=(5.2 * len(groups), 4.4), squeeze=False)
    ylab = r"$\mathcal{W}/\Gamma_0$" if y == "loading.w_over_gamma0" else _short(y)
    for ax, (label, sub) in zip(axs[0], groups):
        cats = set()
        if x is None:  # a one-axis sweep: the load along x, the top speed reached along y (paper Fig. 1f style)
            xs, ys = np.asarray(sub[y], dtype=float), np.asarray(sub.get("v_max", np.full(len(sub), np.nan)), dtype=float)
            ax.plot(xs[np.argsort(xs)], ys[np.argsort(xs)], "-", color="0.6", lw=0.8, zorder=1)
        else:
            xs, ys = np.asarray(sub[x]), np.asarray(sub[y])
        for cat, (marker, colour, _) in STATE_STYLE.items():
            m = np.array([_category(r) == cat for r in sub.to_dict("records")], dtype=bool)
            if m.any():
                cats.add(cat)
                _scatter(ax, xs[m], ys[m], marker, colour, "k", s=60, linewidths=0.5, zorder=3)
        if x is None:
            ax.set_xlabel(ylab)
            ax.set_ylabel(r"$v_{max}/c_s$ reached (marker: the crack's state)")
        else:
            ax.set_xlabel(r"$\Gamma_0/\mu\xi$" if x == "model.gamma0" else _short(x))
            ax.set_ylabel(ylab)
        ax.set_title(label or ds.attrs.get("name", "phase diagram"), fontsize=10)
        ax.grid(alpha=0.3)
        _legend_states(ax, cats)
    return _finish(fig, out_png)


def plot_vc_gdelta(ds, out_png) -> Path:
    """Critical velocity v_c/c_s against g_δ (paper Fig. 8a), one series per β; marker = instability."""
    plt = _plt()
    df = _frame(ds)
    keys = _axes_keys(ds)
    x = _pick(keys, "model.g_delta") or keys[0]
    rest = [k for k in keys if k != x]
    fig, ax = plt.subplots(figsize=(6, 4.4))
    # the velocity of the first instability: the oscillation onset v_c, else the speed at the split
    if "v_split" in df:
        vc = df["v_c"].to_numpy(dtype=float) if "v_c" in df else np.full(len(df), np.nan)
        df = df.assign(v_c=np.where(np.isfinite(vc), vc, df["v_split"].to_numpy(dtype=float)))
    have_vc = "v_c" in df and np.isfinite(df["v_c"].to_numpy(dtype=float)).any()
    cats = set()
    for k, (label, sub) in enumerate(_groups(df, rest, ds)):
        sub = sub.sort_values(x)
        yv = sub["v_c"].to_numpy(dtype=float) if have_vc else sub["v_max"].to_numpy(dtype=float)
        xv = sub[x].to_numpy(dtype=float)
        ax.plot(xv, yv, "-", color=f"C{k}", alpha=0.6, label=label or None)
        for xi, yi, r in zip(xv, yv, sub.to_dict("records")):
            cat = _category(r)
            cats.add(cat)
            marker, colour, _ = STATE_STYLE[cat]
            _scatter(ax, [xi], [yi if np.isfinite(yi) else np.nan], marker, colour, f"C{k}", s=55, linewidths=1.2,
                     zorder=3)
    if (df[x].to_numpy(dtype=float) > 0).all():
        ax.set_xscale("log")
    ax.set_xlabel(r"$g_\delta$")
    ax.set_ylabel(r"$v_c/c_s$" if have_vc else r"$v_{max}/c_s$ (no $v_c$ measured)")
    ax.set_title(ds.attrs.get("name", "v_c vs g_delta"), fontsize=10)
    ax.grid(alpha=0.3)
    h, lbl = ax.get_legend_handles_labels()
    if h:
        ax.add_artist(ax.legend(h, lbl, fontsize=8, loc="lower left"))
    _legend_states(ax, cats)
    return _finish(fig, out_png)


def plot_lambda_ell(ds, out_png) -> Path:
    """Oscillation wavelength λ/ξ against the nonlinear length ℓ/ξ (paper Fig. 5a), with a linear fit."""
    plt = _plt()
    df = _frame(ds)
    keys = _axes_keys(ds)
    if "ell" in df and np.isfinite(df["ell"].to_numpy(dtype=float)).any():
        x, xlabel = "ell", r"$\ell/\xi$"
    else:
        x = _pick(list(df.columns), "model.gamma0", "model.e_c") or keys[0]
        xlabel = {"model.gamma0": r"$\Gamma_0/\mu\xi$ (ℓ not measured)",
                  "model.e_c": r"$e_c/\mu$ (ℓ not measured; ℓ ∝ e_c)"}.get(x, _short(x))
    rest = [k for k in keys if k not in (x, "model.e_c", "model.gamma0")]
    fig, ax = plt.subplots(figsize=(6, 4.4))
    allx, ally = [], []
    for k, (label, sub) in enumerate(_groups(df, rest, ds)):
        xv, yv = sub[x].to_numpy(dtype=float), sub["wavelength"].to_numpy(dtype=float)
        m = np.isfinite(xv) & np.isfinite(yv)
        ax.plot(xv[m], yv[m], "s", color=f"C{k}", label=label or "simulations", markeredgecolor="k")
        allx += list(xv[m])
        ally += list(yv[m])
    if len(allx) >= 2 and np.ptp(allx) > 0:
        slope, icpt = np.polyfit(allx, ally, 1)
        xx = np.linspace(0.0, max(allx) * 1.05, 50)
        ax.plot(xx, icpt + slope * xx, "--", color="0.3", label=f"fit: λ = {icpt:.3g} + {slope:.3g}·x")
    if x == "ell":
        ax.plot([0.0], [13.0], "*", color="tab:green", markersize=14, label="paper, ℓ = 0: λ ≈ 13ξ")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"$\lambda/\xi$")
    ax.set_title(ds.attrs.get("name", "lambda vs ell"), fontsize=10)
    ax.grid(alpha=0.3)
    if not allx:
        ax.text(0.5, 0.5, "no oscillating point", transform=ax.transAxes, ha="center", va="center", color="0.4")
    ax.legend(fontsize=8, loc="best")
    return _finish(fig, out_png)


def plot_amplitude_load(ds, out_png) -> Path:
    """Oscillation amplitude A/ξ against 𝒲/Γ0 near onset (paper Fig. 5d); straight cracks count as A = 0."""
    plt = _plt()
    df = _frame(ds)
    keys = _axes_keys(ds)
    x = _pick(keys, "loading.w_over_gamma0", "loading.delta_y") or keys[0]
    rest = [k for k in keys if k != x]
    fig, ax = plt.subplots(figsize=(6, 4.4))
    cats = set()
    for k, (label, sub) in enumerate(_groups(df, rest, ds)):
        sub = sub.sort_values(x)
        xv = sub[x].to_numpy(dtype=float)
        a = sub["amplitude"].to_numpy(dtype=float).copy()
        recs = sub.to_dict("records")
        for j, r in enumerate(recs):
            if r.get("state") == "straight" and not np.isfinite(a[j]):
                a[j] = 0.0
        m = np.isfinite(a)
        ax.plot(xv[m], a[m], "-", color=f"C{k}", alpha=0.6, label=label or None)
        for xi, ai, r in zip(xv, a, recs):
            cat = _category(r)
            cats.add(cat)
            marker, colour, _ = STATE_STYLE[cat]
            _scatter(ax, [xi], [ai if np.isfinite(ai) else 0.0], marker, colour, "k", s=55, linewidths=0.5, zorder=3,
                     alpha=1.0 if np.isfinite(ai) else 0.4)
    ax.set_xlabel(r"$\mathcal{W}/\Gamma_0$" if x == "loading.w_over_gamma0" else _short(x))
    ax.set_ylabel(r"$A/\xi$")
    if not np.isfinite(df["amplitude"].to_numpy(dtype=float)).any():
        ax.text(0.5, 0.6, "no point oscillated: no amplitude was measured;\nmarkers drawn at A = 0 show each point's state",
                transform=ax.transAxes, ha="center", va="center", fontsize=9, color="0.3")
    ax.set_title(ds.attrs.get("name", "amplitude vs load"), fontsize=10)
    ax.grid(alpha=0.3)
    _legend_states(ax, cats)
    return _finish(fig, out_png)


def _gamma_curve(run_dir: Path, edges):
    """(v, Γ/Γ0) of one centred-crack run: the speed bins of summary["analysis"]["gamma"], else binned
    from the time series (Gamma_J column, or a J column divided by v); None without data."""
    from dynfrac.diagnostics.gamma import bin_by_speed, gamma_from_J
    from dynfrac.io import read_timeseries

    try:
        summ = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    bins = ((summ.get("analysis") or {}).get("gamma") or {}).get("bins")
    if isinstance(bins, dict) and bins.get("v") and bins.get("Gamma_J_over_Gamma0"):
        v = np.array([np.nan if x is None else x for x in bins["v"]], dtype=float)
        g = np.array([np.nan if x is None else x for x in bins["Gamma_J_over_Gamma0"]], dtype=float)
        m = np.isfinite(v) & np.isfinite(g)
        return v[m], g[m]
    try:
        gamma0 = float((summ.get("model") or {}).get("Gamma0"))
    except (TypeError, ValueError):
        return None
    ts_path = run_dir / "timeseries.csv"
    ts = read_timeseries(ts_path) if ts_path.is_file() else {}
    if not ts or "v" not in ts:
        return None
    v = np.asarray(ts["v"], dtype=float)
    numeric = {n: c for n, c in ts.items() if np.issubdtype(np.asarray(c).dtype, np.number)}
    if "Gamma_J" in numeric:
        g = np.asarray(numeric["Gamma_J"], dtype=float)
    else:
        jcols = [n for n in numeric if n == "J" or n.startswith("J_")]
        if not jcols:
            return None
        g = gamma_from_J(np.asarray(numeric[sorted(jcols)[0]], dtype=float), v)
    vc, gm, _, cnt = bin_by_speed(np.abs(v), g / gamma0, edges)
    m = (cnt > 0) & np.isfinite(gm)
    return vc[m], gm[m]


def plot_gamma_v(ds, out_png) -> Path:
    """Γ(v)/Γ0 against v/c_s (paper Fig. 4a), one curve per point, from the J-integral time series."""
    plt = _plt()
    df = _frame(ds)
    keys = _axes_keys(ds)
    out_dir = ds.attrs.get("out_dir")
    fig, ax = plt.subplots(figsize=(6, 4.4))
    edges = np.linspace(0.0, 1.0, 21)
    drawn = 0
    for k, r in enumerate(df.to_dict("records")):
        label = ", ".join(f"{_short(kk)} = {_fmtv(r[kk])}" for kk in keys if kk in r)
        curve = _gamma_curve(Path(out_dir) / r["run_dir"], edges) if out_dir and r.get("run_dir") else None
        marker = "s" if str(r.get("model.degradation", "kkl")) == "kkl" else "D"
        if curve is not None and len(curve[0]):
            ax.plot(curve[0], curve[1], marker=marker, linestyle="-", color=f"C{k}", label=label, markersize=5)
            drawn += 1
        elif np.isfinite(float(r.get("gamma", np.nan))) and np.isfinite(float(r.get("v_max", np.nan))):
            ax.plot([r["v_max"]], [r["gamma"]], marker=marker, linestyle="", color=f"C{k}", label=label + " (Γ)")
            drawn += 1
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set_xlabel(r"$v/c_s$")
    ax.set_ylabel(r"$\Gamma(v)/\Gamma_0$")
    ax.set_title(ds.attrs.get("name", "Gamma(v)"), fontsize=10)
    ax.grid(alpha=0.3)
    if drawn:
        ax.legend(fontsize=8, loc="best")
    else:
        ax.text(0.5, 0.5, "no J-integral data", transform=ax.transAxes, ha="center", va="center", color="0.4")
    return _finish(fig, out_png)


@dataclass(frozen=True)
class Study:
    """One of the paper's studies: its figure and what it shows."""

    name: str
    figure: str
    description: str
    plot: Callable


STUDIES: dict[str, Study] = {
    "phase-diagram": Study("phase-diagram", "7a/7b", "crack states over 𝒲/Γ0 × Γ0/μξ", plot_phase_diagram),
    "vc-gdelta": Study("vc-gdelta", "8a", "critical velocity v_c against g_δ for two β", plot_vc_gdelta),
    "lambda-ell": Study("lambda-ell", "5a", "oscillation wavelength λ against the nonlinear length ℓ",
                        plot_lambda_ell),
    "amplitude-load": Study("amplitude-load", "5d", "oscillation amplitude A against 𝒲/Γ0 near onset",
                            plot_amplitude_load),
    "gamma-v": Study("gamma-v", "4a", "fracture energy Γ(v)/Γ0 against v for two β", plot_gamma_v),
}


def plot_study(ds, out_png, study: str | None = None) -> Path:
    """Draw the figure of ``study`` (default: the dataset's ``plot`` attribute) into ``out_png``."""
    name = study or ds.attrs.get("plot")
    if name not in STUDIES:
        raise ValueError(f"unknown study figure {name!r}; known: {', '.join(STUDIES)}")
    return STUDIES[name].plot(ds, out_png)
