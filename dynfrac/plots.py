"""Figures of a run directory (matplotlib, Agg). Pure functions of saved data.

``run_figures(run_dir)`` writes into ``run_dir/figures``:
  velocity.png         v/c_s against d/H (paper Fig. 1f), with c_R of the linear material
  phi_undeformed.png   φ of the last snapshot in the undeformed frame, with the tip path
  strain_deformed.png  the deformed frame coloured by e_strain/μ on a log scale, and a zoom on the tip
                       (paper Fig. 1a)
  crack_path.png       the whole lab-frame crack path: every snapshot's φ = ½ contour and the tip path
  contours.png         φ = ½ contours of the last snapshots, at equal time intervals, around the tip
                       (paper Figs. 7c–f, 8b–f)
  energy.png           the energy budget as changes since t = 0: ΔT, ΔU, dissipated, damped, treadmill,
                       and their sum (which closes when nothing else enters)

``dynfrac.analysis.analyze_run`` draws its own figures with ``tip_path_figure``, ``eps_yy_figure``,
``energy_totals_figure`` (energy_totals.png: the totals T, U, dissipated, E_total, beside the run's energy.png) and
``gamma_v_figure``. Every figure is saved by ``_save``.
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
    from .kernels.operators import element_F

    E = energy_on(params.physics.energy, element_F(ux, uy, spacing), params.j_min)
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



def _contours(phi: np.ndarray, x: np.ndarray, y: np.ndarray, level: float = 0.5) -> list[np.ndarray]:
    """The φ = level contour lines of one snapshot as (n, 2) arrays of (x, y) (contourpy, marching squares)."""
    import contourpy

    gen = contourpy.contour_generator(x, y, np.asarray(phi, dtype=np.float64), line_type="Separate")
    return [ln for ln in gen.lines(level) if len(ln) > 1]


def _title(cfg) -> str:
    params = cfg.model_params()
    w = cfg.loading.w_over_gamma0
    wt = f", W/Γ0 = {w:.3g}" if w else ""
    return (f"{params.energy}, {params.degradation}{wt}, H = {cfg.grid.height:g}ξ, "
            f"g_δ = {params.g_delta:g}, β = {params.beta:g}")


def _snapshots(ds):
    """(time, x_lab, y, phi, ux, uy) of every snapshot."""
    for k in range(ds.sizes.get("time", 0)):
        s = ds.isel(time=k)
        yield (float(s["time"]), s["x"].values + float(s["x_offset"].values), s["y"].values,
               s["phi"].values, s["ux"].values.astype(float), s["uy"].values.astype(float))


def _plot_tip_path(ax, x, y, style="r", lw=0.9, label="tip path", jump=2.0):
    """The tip path as a line broken where the tip jumps sideways by more than ``jump`` ξ between rows (after a
    split the leading tip alternates between the branches: joined, the line would paint the fork solid), the
    rows after the first jump also as dots."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size == 0:
        return
    cut = np.flatnonzero(np.abs(np.diff(y)) > jump) + 1
    xb, yb = np.insert(x, cut, np.nan), np.insert(y, cut, np.nan)
    ax.plot(xb, yb, style + "-", lw=lw, label=label if cut.size == 0 else f"{label} (after the split: each row's leading tip)")
    if cut.size:
        ax.plot(x[cut[0]:], y[cut[0]:], style + ".", ms=1.5)


def phi_figure(snap, ts, out: Path, title: str) -> None:
    plt = _plt()
    t, x, y, phi, _, _ = snap
    aspect = (y[-1] - y[0]) / max(x[-1] - x[0], 1e-9)
    fig, ax = plt.subplots(figsize=(9, max(2.5, min(7.0, 7.0 * aspect) + 1.3)))
    im = ax.pcolormesh(x, y, phi, shading="auto", cmap="gray", vmin=0, vmax=1)
    if ts is not None:
        m = np.asarray(ts["t"], float) <= t + 1e-9
        _plot_tip_path(ax, np.asarray(ts["x_tip"])[m], np.asarray(ts["y_tip"])[m], lw=0.8, label="tip path (to this time)")
        ax.legend(loc="upper left", fontsize=8)
    ax.set_aspect("equal")
    ax.set(xlabel="x/ξ (lab frame)", ylabel="y/ξ", xlim=(x[0], x[-1]))
    ax.set_title(f"{title}\nφ, undeformed frame, t = {t:.1f} ξ/c_s", fontsize=9)
    fig.colorbar(im, ax=ax, shrink=0.7, label="φ (1 intact, 0 broken)")
    _save(fig, out)


def strain_figure(snap, params, spacing: float, tip_xy, out: Path, title: str, far_field: float | None) -> None:
    """e_strain/μ in the deformed frame, log colour scale clipped to [far field / 3, 99.9th percentile],
    whole strip and a 20ξ × 20ξ zoom on the tip."""
    from matplotlib.colors import LogNorm

    plt = _plt()
    t, x, y, phi, ux, uy = snap
    e = node_strain_energy(ux, uy, params, spacing)
    e = np.where(phi < 0.5, np.nan, e)
    X, Y = np.meshgrid(x, y)
    good = e[np.isfinite(e) & (e > 0)]
    if good.size == 0:
        return
    hi = float(np.percentile(good, 99.9))
    lo = far_field / 3.0 if far_field and far_field > 0 else float(np.percentile(good, 5))
    lo = min(lo, hi / 10.0)
    norm = LogNorm(vmin=lo, vmax=hi)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [2.2, 1]})
    ax = axes[0]
    im = ax.pcolormesh(X + ux, Y + uy, np.clip(e, lo, hi), shading="gouraud", cmap="viridis", norm=norm)
    ax.set_aspect("equal")
    ax.set(xlabel="(x + u_x)/ξ", ylabel="(y + u_y)/ξ")
    ax.set_title(f"{title}\ne_strain/μ, deformed frame (broken φ < ½ blank), t = {t:.1f} ξ/c_s", fontsize=9)
    xt, yt = tip_xy
    if np.isfinite(xt):
        ax.add_patch(plt.Rectangle((xt - 10, yt - 10), 20, 20, fill=False, ec="r", lw=0.8))
        z = axes[1]
        m = (np.abs(X - xt) < 12) & (np.abs(Y - yt) < 12)
        rows = np.nonzero(m.any(axis=1))[0]
        cols = np.nonzero(m.any(axis=0))[0]
        sl = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
        z.pcolormesh((X + ux)[sl], (Y + uy)[sl], np.clip(e, lo, hi)[sl], shading="gouraud", cmap="viridis", norm=norm)
        z.set_aspect("equal")
        z.set(xlim=(xt - 10, xt + 10), ylim=(yt - 10, yt + 10), xlabel="(x + u_x)/ξ", ylabel="(y + u_y)/ξ")
        z.set_title(f"zoom: 20ξ around the tip (x = {xt:.1f}ξ)", fontsize=9)
    else:
        axes[1].axis("off")
    fig.colorbar(im, ax=axes, shrink=0.8, label="e_strain/μ (log scale)")
    fig.savefig(out, dpi=110)
    plt.close(fig)


def crack_path_figure(snaps, ts, out: Path, title: str) -> None:
    """The lab-frame crack: every snapshot's φ = ½ contour (grey, later darker) and the tip path (red)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(10, 5.6), gridspec_kw={"height_ratios": [1, 1.3]})
    n = len(snaps)
    ymax = 0.0
    for k, (t, x, y, phi, _, _) in enumerate(snaps):
        c = str(0.75 - 0.6 * k / max(n - 1, 1))
        for ln in _contours(phi, x, y):
            for ax in axes:
                ax.plot(ln[:, 0], ln[:, 1], color=c, lw=0.6)
            ymax = max(ymax, float(np.max(np.abs(ln[:, 1]))))
    if ts is not None:
        for ax in axes:
            _plot_tip_path(ax, ts["x_tip"], ts["y_tip"])
    H = float(snaps[-1][2][-1] - snaps[-1][2][0]) if snaps else 1.0
    axes[0].set_aspect("equal")
    axes[0].set(ylim=(-H / 2, H / 2), ylabel="y/ξ")
    axes[0].set_title(f"{title}\nthe crack in the lab frame (φ = ½ of {n} snapshots, lighter = earlier), true aspect",
                      fontsize=9)
    yl = max(1.5 * ymax, 0.5)
    axes[1].set(ylim=(-yl, yl), xlabel="x/ξ (lab frame)", ylabel="y/ξ (stretched)")
    axes[1].set_title("the same, y stretched", fontsize=9)
    axes[1].legend(loc="upper left", fontsize=8)
    _save(fig, out)


def contour_sequence_figure(snaps, out: Path, title: str, n: int = 8) -> None:
    """φ = ½ contours of the last ``n`` snapshots (equal time intervals), coloured by time, framed on the
    stretch of crack their tips cover (y stretched when that stretch is long)."""
    plt = _plt()
    sel = snaps[-n:]
    if not sel:
        return
    fig, ax = plt.subplots(figsize=(10, 4))
    cmap = plt.get_cmap("viridis")
    fronts, ys_front = [], []
    for k, (t, x, y, phi, _, _) in enumerate(sel):
        col = cmap(k / max(len(sel) - 1, 1))
        lines = _contours(phi, x, y)
        for i, ln in enumerate(lines):
            ax.plot(ln[:, 0], ln[:, 1], color=col, lw=1.0, label=f"t = {t:.1f}" if i == 0 else None)
        if lines:
            xa = np.concatenate([ln[:, 0] for ln in lines])
            ya = np.concatenate([ln[:, 1] for ln in lines])
            fronts.append(float(xa.max()))
            ys_front.append(float(np.max(np.abs(ya[xa > xa.max() - 15.0]))))
    if fronts:
        x_lo, x_hi = min(fronts) - 15.0, max(fronts) + 5.0
        ym = max(1.4 * max(ys_front), 2.0)
        ax.set_xlim(x_lo, x_hi)
        ax.set_ylim(-ym, ym)
        stretch = (x_hi - x_lo) / (2 * ym) / 2.5
        if stretch <= 1.0:
            ax.set_aspect("equal")
            ylab = "y/ξ"
        else:
            ylab = f"y/ξ (stretched ×{stretch:.2g})"
    else:
        ylab = "y/ξ"
    dt = sel[1][0] - sel[0][0] if len(sel) > 1 else float("nan")
    ax.set(xlabel="x/ξ (lab frame)", ylabel=ylab)
    ax.set_title(f"{title}\nφ = ½ contours every {dt:.3g} ξ/c_s (the last {len(sel)} snapshots)", fontsize=9)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    _save(fig, out)


def energy_figure(ts: dict, out: Path, title: str = "") -> None:
    """The budget as changes since the first row: with fixed grips ΔT + ΔU + dissipated + damped + treadmill = 0."""
    plt = _plt()
    t = np.asarray(ts["t"], float)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    d = lambda c: np.asarray(ts[c], float) - float(np.asarray(ts[c], float)[0])  # noqa: E731
    ax.plot(t, d("T"), lw=1.0, label="ΔT (kinetic)")
    ax.plot(t, d("U"), lw=1.0, label="ΔU (strain + gradient + w)")
    ax.plot(t, d("dissipated"), lw=1.0, label="dissipated ∫2D dt (phase field)")
    total = d("T") + d("U") + d("dissipated")
    if "damped" in ts and np.isfinite(np.asarray(ts["damped"], float)).all():
        ax.plot(t, d("damped"), lw=1.0, label="damped (Kelvin bands)")
        ax.plot(t, d("treadmill"), lw=1.0, label="treadmill (dropped − appended columns)")
        total = total + d("damped") + d("treadmill")
        lab = "sum (closes: 0 up to the damping quadrature)"
    else:
        lab = "ΔT + ΔU + dissipated (damping, treadmill not booked)"
    ax.plot(t, total, "k--", lw=1.2, label=lab)
    ax.axhline(0.0, color="0.6", lw=0.6)
    terms = [d(c) for c in ("T", "U", "dissipated", "damped", "treadmill") if c in ts]
    scale = max(max(float(np.nanmax(np.abs(x))) for x in terms), 1e-30)
    ax.set(xlabel="t c_s/ξ", ylabel="energy change / μξ² (per unit thickness)")
    ax.set_title(f"{title}\nenergy budget; sum at the end: {total[-1]:+.3g} ({total[-1] / scale:+.2%} of the largest term)",
                 fontsize=9)
    ax.legend(fontsize=7, loc="best")
    _save(fig, out)


# ------------------------------------------------------------------ the figures of dynfrac.analysis.analyze_run
def tip_path_figure(ts, path_info, out: Path, title=""):
    """y_tip(x_tip) with λ, A and the onset of ``path_info`` (``diagnostics.oscillation.path_measurements``)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.2))
    x, y = np.asarray(ts["x_tip"], float), np.asarray(ts["y_tip"], float)
    _plot_tip_path(ax, x, y, style="k", lw=1.0)
    txt = "not oscillating"
    if path_info.get("oscillating"):
        txt = (f"λ = {path_info['wavelength']:.3g} ξ, A = {path_info['amplitude']:.3g} ξ, "
               f"onset x = {path_info['onset_x']:.4g} ξ, $v_c$ = {path_info['v_c']:.3g} $c_s$")
        ax.axvline(path_info["onset_x"], color="r", ls="--", lw=0.8, label="onset")
        ax.axhspan(-path_info["amplitude"], path_info["amplitude"], color="r", alpha=0.08, label="±A")
    ax.set_title(f"{title}\n{txt}", fontsize=9)
    ax.set_xlabel("$x_{tip}/\\xi$")
    ax.set_ylabel("$y_{tip}/\\xi$")
    ax.legend(loc="best", fontsize=8)
    _save(fig, out)


def eps_yy_figure(eps, v, out: Path, title=""):
    """ε_yy(x, y = 0) on the crack line: the whole profile, and a zoom on the 0–20ξ ahead of the tip whose
    scale is set by the data there (so the dip ahead of an ℓ = 0 crack at v > 0.73 c_s shows)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    d, e = np.asarray(eps["x_minus_tip"], float), np.asarray(eps["eps_yy"], float)
    ahead = (d >= 0.0) & (d <= 20.0) & np.isfinite(e)
    for ax, zoom in zip(axes, (False, True)):
        ax.plot(d, e, "k.-", lw=1.0, ms=3)
        ax.axhline(0.0, color="gray", lw=0.6)
        if np.isfinite(eps.get("far_field_strain", np.nan)):
            ax.axhline(eps["far_field_strain"], color="b", ls=":", lw=0.8, label="grip strain $2\\delta_y/H$")
        if np.isfinite(eps.get("x_min", np.nan)):
            ax.plot([eps["x_min"]], [eps["min"]], "ro", ms=5, label=f"min at {eps['x_min']:.2f} ξ")
        ax.set_xlabel("$(x - x_{tip})/\\xi$")
        ax.set_ylabel("$\\epsilon_{yy}(x, y=0)$")
        if zoom and ahead.any():
            lo, hi = float(np.min(e[ahead])), float(np.max(e[ahead]))
            pad = 0.1 * max(hi - lo, 1e-6)
            ax.set_xlim(0.0, 20.0)
            ax.set_ylim(min(lo, 0.0) - pad, hi + pad)
            ax.set_title("zoom: the 20ξ ahead of the tip", fontsize=9)
        else:
            ax.set_title(f"{title}\nv = {v:.3g} $c_s$", fontsize=9)
        ax.legend(loc="best", fontsize=8)
    _save(fig, out)


def energy_totals_figure(ts, out: Path, title=""):
    """T, U, dissipated and their sum E_total against t (the totals, not the changes of ``energy_figure``)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    t = np.asarray(ts["t"], float)
    for c, lab in (("T", "T (kinetic)"), ("U", "U (potential)"), ("dissipated", "dissipated $\\int 2D\\,dt$"),
                   ("E_total", "T + U + dissipated")):
        if c in ts:
            ax.plot(t, np.asarray(ts[c], float), lw=1.0, label=lab)
    ax.set_xlabel("$t\\,c_s/\\xi$")
    ax.set_ylabel("energy / $\\mu\\xi^2$")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="best", fontsize=8)
    _save(fig, out)


def gamma_v_figure(ts, gamma, out: Path, title=""):
    """Γ/Γ0 against v/c_s: every settled row (dots) and the speed-bin means (lines); ``gamma``:
    ``diagnostics.gamma.gamma_measurements`` of ``ts``."""
    from .diagnostics.gamma import SKIP_DISTANCE, gamma_from_timeseries

    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    G0 = gamma["Gamma0"]
    gs = gamma_from_timeseries(ts, G0)
    x = np.asarray(ts["x_tip"], float)
    ok = np.isfinite(x) & (x - x[0] >= SKIP_DISTANCE)
    b = gamma["bins"]
    for key, vk, bv, mk, col, lab in (
            ("Gamma_J", "v", "v", "o-", "C0", "$\\mathcal{J}/v$ (box $b_2$)"),
            ("Gamma_Jc2", "v_c", "v_c", "^-", "C2", "$(\\mathcal{J} - dE_{box}/dt)/v$ (box $b_2$)"),
            ("Gamma_diss", "v_c", "v_c", "s-", "C1", "$\\Gamma_0 + \\chi^{-1} v\\int(\\partial_x\\phi)^2$"),
            ("Gamma_E", "v_c", "v_c", "d-", "C3", "energy consumed per unit growth")):
        ax.plot(gs[vk][ok], gs[key][ok] / G0, ".", ms=2, alpha=0.35, color=col)
        bkey = {"Gamma_J": "Gamma_J_over_Gamma0", "Gamma_Jc2": "Gamma_Jc_over_Gamma0",
                "Gamma_diss": "Gamma_diss_over_Gamma0", "Gamma_E": "Gamma_E_over_Gamma0"}[key]
        ax.plot(b[bv], b[bkey], mk, color=col, label=lab, ms=4)
    ax.axhline(1.0, color="gray", lw=0.6)
    vals = np.concatenate([np.asarray(b[k], float) for k in
                           ("Gamma_J_over_Gamma0", "Gamma_Jc_over_Gamma0", "Gamma_diss_over_Gamma0",
                            "Gamma_E_over_Gamma0")])
    vals = vals[np.isfinite(vals)]
    if vals.size:
        ax.set_ylim(min(0.9, vals.min() - 0.05), max(1.2, vals.max() + 0.05))
    ax.set_xlabel("$v/c_s$")
    ax.set_ylabel("$\\Gamma(v)/\\Gamma_0$")
    ax.set_xlim(0, 1)
    ax.set_title(title, fontsize=9)
    ax.legend(loc="best", fontsize=8)
    _save(fig, out)


def _save(fig, path, dpi: float = 110, *, software_stamp: bool = False) -> Path:
    """tight_layout, save ``fig`` as ``path`` (creating its folder) at ``dpi``, close it; returns the path.

    The PNG carries no "Software" (matplotlib version) stamp, so its bytes do not depend on the installed
    matplotlib, unless ``software_stamp`` (matplotlib's default, which the study figures keep).
    """
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, metadata=None if software_stamp else {"Software": None})
    plt.close(fig)
    return path


def run_figures(run_dir) -> list[Path]:
    """Write the standard figures of a run (see the module docstring); returns the paths written."""
    from .io import RunDirectory, open_fields, read_timeseries

    rd = RunDirectory(run_dir)
    cfg = rd.load_config()
    params = cfg.model_params()
    out: list[Path] = []
    ts = read_timeseries(rd.timeseries) if rd.timeseries.is_file() else None
    title = _title(cfg)
    rd.figures.mkdir(parents=True, exist_ok=True)
    if ts is not None and len(ts["step"]) > 1:
        p = rd.figures / "velocity.png"
        velocity_figure(ts, p, title)
        out.append(p)
        p = rd.figures / "energy.png"
        energy_figure(ts, p, title)
        out.append(p)
    if rd.fields.exists():
        ds = open_fields(rd.fields)
        snaps = list(_snapshots(ds))
        if snaps:
            last = snaps[-1]
            tip = (float("nan"), float("nan"))
            if ts is not None:
                k = int(np.argmin(np.abs(np.asarray(ts["t"], float) - last[0])))
                tip = (float(ts["x_tip"][k]), float(ts["y_tip"][k]))
            for name, fn in (("phi_undeformed.png", lambda p: phi_figure(last, ts, p, title)),
                             ("strain_deformed.png",
                              lambda p: strain_figure(last, params, cfg.grid.spacing, tip, p, title,
                                                      _far_field_energy(cfg))),
                             ("crack_path.png", lambda p: crack_path_figure(snaps, ts, p, title)),
                             ("contours.png", lambda p: contour_sequence_figure(snaps, p, title))):
                p = rd.figures / name
                fn(p)
                if p.exists():
                    out.append(p)
    return out


def _far_field_energy(cfg) -> float | None:
    """e_strain/μ of the intact far field under the grips (uniaxial strain, no lateral strain)."""
    try:
        from .model import ENERGIES

        s = cfg.far_field_strain()
        e = ENERGIES[cfg.model.energy].energy.py_func(1.0, 0.0, 0.0, 1.0 + s, cfg.model.j_min)
        return float(e)
    except Exception:
        return None
