"""Recompute every crack measurement of a run directory without re-running it.

``analyze_run(run_dir)`` reads what a run wrote (config.toml, timeseries.csv,
fields.zarr, checkpoints/) and stores the measurements in summary.json under
the key ``"analysis"`` (an atomic rewrite that keeps every other key), and
writes figures into ``run_dir/figures``. It is a pure function of the saved
data: calling it twice gives the same ``"analysis"`` and the same figure
files. It works on runs of both setups (strip, centered), on runs that stopped
early (a few rows, no snapshot, no summary yet), and never raises for missing
optional data: a measurement that cannot be made is ``null``.

Units: lengths ξ, times ξ/c_s, speeds c_s, energies μ ξ² (per unit thickness),
Γ μ ξ, angles degrees. Every number in ``"analysis"`` is JSON-safe (NaN and
±inf are written as null).

Contents of ``"analysis"``:

- ``source``: the snapshot the field measurements use — the newest of the last
  field snapshot (fields.zarr) and the last readable checkpoint (by step; the
  checkpoint wins a tie, being full precision): kind, step, t, v (the tip speed
  from the time series at that step).
- ``path``: the tip path y_tip(x_tip) from the time series
  (``diagnostics.oscillation.analyze_path``; for the centred crack the
  right-hand tip): oscillating, λ (wavelength), A (amplitude), onset_x,
  n_cycles, noise, threshold, x_range, the envelope's noise_floor, amplitude_saturated, growth_rate and
  onset_x_envelope (where the amplitude starts to grow exponentially; no amplitude threshold), and v_c = the
  smoothed speed when the tip first reaches onset_x_envelope (else onset_x; ``onset_velocity``, averaged over
  1 ξ/c_s; set whenever the growth is measured, even before the path is classified oscillating), v_c_cycles
  that at onset_x; v_split = the speed when it was
  ``SPLIT_LEAD`` (5 ξ) short of the split point — the fork of the φ = ½ contours lies ~3 ξ past where
  the tip starts to deviate and decelerate — and v_fork = the speed at the fork (both null without a split). When the snapshot
  shows a split, the path is analysed up to the split point (the parent path).
- ``tip``: tip (x, y) of the snapshot — the front of the crack's own φ < ½ region
  (``diagnostics.tip.locate_tip`` with the setup's ``crack_anchor``; damage not connected to the crack is not it).
- ``tip_series``: rows, t_end, x_tip_end, v_end and v_max (after the first ``diagnostics.tip.TRANSIENT_TIME``) from
  the centred Savitzky–Golay speed (``speed_window``, default ``diagnostics.tip.SAVGOL_WINDOW`` ξ/c_s);
  v_max_trailing / v_end_trailing: the run's own trailing 1 ξ/c_s slope (which shows the stick–slip spikes),
  d_over_H_end.
- ``speeds``: ``diagnostics.tip.speed_report``: the smoothed v_max, v_mean, v_end; ``stick_slip`` (period and
  amplitude of x(t) − smooth, the lattice period Δ/v̄, the sampling's Nyquist period); c_s_prestretched,
  c_R_prestretched, c_d_prestretched of the far field (``model.waves``) and, for c_R and c_s, the longest
  stretch of smoothed speed above them (``above``). ``warnings``: one line per sustained excess (longer than
  one smoothing window).
- ``split``: ``diagnostics.branches.split_info`` of the snapshot (for the
  centred crack: of its right half, x ≥ x_centre): split, n_branches, split_x,
  split_y, half_angle, angles, symmetric, branch tips.
- ``state``: ``diagnostics.state.classify`` — straight / oscillatory / tip-split /
  tip-split-after-oscillation (null without a snapshot: then the path alone
  decides between straight and oscillatory and ``state_from`` says "path").
- ``ell``: the nonlinear length ℓ (``diagnostics.fields.nonlinear_length``)
  inside the square of side H/2 centred on the snapshot's tip (away from the
  grips, whose uniform strain is itself nonlinear for neo-Hookean), and
  ``ell_full`` over the whole grid.
- ``eps_yy``: ε_yy(x, y = 0) ahead of the snapshot's tip
  (``diagnostics.fields.eps_yy_ahead``) at element centres from 1 ξ behind the
  tip to min(H/2, the right edge) ahead: lists ``x_minus_tip`` and ``eps_yy``,
  the far-field grip strain, the minimum over 0.5 ξ ≤ x − x_tip and its
  position, and whether ε_yy < 0 somewhere there.
- ``energy``: from the time series: t, T, U, dissipated, E_total at the first and
  last rows, and E_total's change relative to E_total at t = 0 (the Kelvin damping
  and the grips are not in the balance, so this is not zero in general).
- ``gamma`` (centred runs, from the J columns of the time series; ``gamma_series`` gives the per-row
  values): four estimates of Γ(v) of the right tip, on the rows after the tip has moved
  ``SKIP_DISTANCE`` (2 ξ) from its seed (the seed's start-up transient):

  * Γ_J = J_b2/v — the paper's 𝒥/v (column ``Gamma_J``; exact for a steady crack only);
  * Γ_Jc,k = (𝒥_k − dE_bk/dt)/v for the three boxes — the J-integral with the non-steady term of the
    moving box removed (the flux into a box moving with the tip is vΓ + dE_box/dt), with the centred
    speed v_c (least-squares slope of x_tip(t) over 1 ξ/c_s) instead of the run's trailing one;
  * Γ_diss = Γ0 + χ⁻¹ v_c ∫(∂_xφ)² dV over |x − x_tip| ≤ 0.3H (column ``Gamma_diss`` rescaled to v_c): the
    paper's steady-state dissipation formula, which takes the wake's phase-field energy per unit length to
    be exactly Γ0;
  * Γ_E: the phase-field energy created plus the energy dissipated, per unit growth of both tips (global).

  ``bins``: per speed bin of width 0.05 c_s the mean (std, count) of each Γ/Γ0; ``b_independence``: mean
  J_b1/J_b2, J_b3/J_b2 (raw) and Γ_Jc,1/Γ_Jc,2, Γ_Jc,3/Γ_Jc,2 (corrected) and the largest corrected
  spread; ``low_speed``: means for 0.02 < v ≤ 0.3 (``LOW_SPEED``) and the v → 0 intercept of a linear fit
  of Γ_Jc,2/Γ0 for v ≤ 0.5 (``INTERCEPT_SPEED``; null unless the fitted speeds span ≥ 0.15 c_s); ``agreement``: mean Γ_J/Γ_diss, Γ_Jc/Γ_diss,
  Γ_Jc/Γ_E, Γ_diss/Γ_E for v ≥ 0.3 (``AGREEMENT_SPEED``). Both setups get ``Gamma_diss_snapshot``:
  Γ0 + χ⁻¹ v ∫(∂_xφ)² dV of the snapshot over |x − x_tip| ≤ 0.3H (null while that window still holds the
  initial crack's end, whose frozen step in φ would count).
- ``figures``: the figure files written (names relative to figures/):
  tip_path.png (y_tip(x_tip) with λ, A, onset), eps_yy.png (ε_yy(x, 0) ahead of the snapshot's tip),
  energy.png (T, U, dissipated, their sum against t), gamma_v.png (Γ/Γ0 against v/c_s, centred runs).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .diagnostics.branches import snapshot_split, split_info  # noqa: F401  (snapshot_split: re-exported)
from .diagnostics.fields import eps_yy_ahead, nonlinear_length
from .diagnostics.gamma import bin_by_speed, tip_speed
from .diagnostics.jintegral import gamma_from_dissipation
from .diagnostics.oscillation import analyze_path, onset_velocity
from .diagnostics.state import classify
from .io.atomic import json_safe  # noqa: F401  (re-exported: validation scripts use dynfrac.analysis.json_safe)
from .diagnostics.tip import (SAVGOL_WINDOW, TRANSIENT_TIME, VELOCITY_WINDOW, locate_tip, savgol_speed,
                              speed_report)
from .io import CheckpointError, RunDirectory, atomic_write_json, list_checkpoints, read_checkpoint, read_timeseries
from .kernels.common import Clock

#: ξ before the split point (fork) at which v_split is read
SPLIT_LEAD = 5.0

FIELD_NAMES = ("phi", "ux", "uy", "vx", "vy")
SPEED_BIN = 0.05
LOW_SPEED = (0.02, 0.3)  # c_s: the "slow crack" window
INTERCEPT_SPEED = 0.5  # c_s: Γ_Jc(v) is fitted linearly for v ≤ this and extrapolated to v = 0 …
MIN_FIT_SPAN = 0.15  # c_s: … when the fitted speeds span at least this much
DISS_WINDOW = 0.3  # H: the snapshot's Γ_diss integrates |x − x_tip| ≤ 0.3H (as the centred setup's column)
SKIP_DISTANCE = 2.0  # ξ: Γ statistics skip rows before the tip has left its seed position by this much
AGREEMENT_SPEED = 0.3


# ------------------------------------------------------------------ JSON safety
def _f(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


# ------------------------------------------------------------------ reading
def _timeseries(rd: RunDirectory) -> dict:
    if not rd.timeseries.is_file():
        return {}
    try:
        ts = read_timeseries(rd.timeseries)
    except Exception:  # noqa: BLE001 - an unreadable series is "no series"
        return {}
    return ts if ts and "step" in ts else {}


def _last_checkpoint(rd: RunDirectory):
    for step, path in reversed(list_checkpoints(rd.checkpoints)):
        try:
            state, _ = read_checkpoint(path)
        except CheckpointError:
            continue
        arrs = {k: np.asarray(getattr(state, k), dtype=np.float64) for k in FIELD_NAMES}
        return {"kind": "checkpoint", "step": int(state.step), "x0": float(state.extra.get("x0", 0.0)),
                "arrays": arrs, "dissipated": float(state.dissipated)}
    return None


def _last_field_snapshot(rd: RunDirectory):
    if not rd.fields.exists():
        return None
    try:
        from .io import open_fields

        ds = open_fields(rd.fields)
        if ds.sizes.get("time", 0) == 0:
            return None
        last = ds.isel(time=-1)
        arrs = {k: np.asarray(last[k].values, dtype=np.float64) for k in FIELD_NAMES}
        return {"kind": "fields", "step": int(last["step"].values), "x0": float(last["x_offset"].values),
                "arrays": arrs, "t": float(last["time"].values)}
    except Exception:  # noqa: BLE001 - a broken store is "no snapshot"
        return None


def latest_snapshot(run_dir):
    """The newest field data of a run: a dict with kind ('checkpoint' | 'fields'), step, x0 and
    arrays (phi, ux, uy, vx, vy as float64), or None."""
    rd = RunDirectory(run_dir)
    ck = _last_checkpoint(rd)
    fs = _last_field_snapshot(rd)
    if ck is None:
        return fs
    if fs is None:
        return ck
    return fs if fs["step"] > ck["step"] else ck


def _value_at_step(ts: dict, name: str, step: int) -> float:
    if not ts or name not in ts or len(ts["step"]) == 0:
        return float("nan")
    st = np.asarray(ts["step"], dtype=float)
    val = np.asarray(ts[name], dtype=float)
    k = np.nonzero(st == step)[0]
    if k.size:
        return float(val[k[-1]])
    m = np.isfinite(val)
    if m.sum() < 2 or step < st[m][0] or step > st[m][-1]:
        return float("nan")
    return float(np.interp(step, st[m], val[m]))


# ------------------------------------------------------------------ measurements
def snapshot_measurements(arrays: dict, x0: float, setup, params, v: float) -> dict:
    """Tip, split, ℓ and ε_yy ahead of the tip of one snapshot (see the module docstring).

    ``arrays``: phi, ux, uy, vx, vy node arrays; ``x0``: x of column 0; ``setup``: the run's setup object
    (for the spacing, y0, H and, for the centred crack, x_centre); v: the tip speed (for Γ_diss).
    """
    h = setup.grid.spacing
    y0 = setup.y0
    H = setup.height
    phi, ux, uy = arrays["phi"], arrays["ux"], arrays["uy"]
    ny, nx = phi.shape
    tip = locate_tip(phi, h, x0, y0, anchor=setup.crack_anchor)  # the crack's own front, not any damage
    out: dict = {"tip": {"x": tip.x, "y": tip.y, "found": bool(tip.found)}}
    try:
        si = snapshot_split(phi, setup, x0)
        out["split_obj"] = si
        out["split"] = {"split": bool(si.split), "n_branches": int(si.n_branches), "split_x": si.split_x,
                        "split_y": si.split_y, "half_angle": si.half_angle, "angles": list(si.angles),
                        "symmetric": bool(si.symmetric) if si.split else None,
                        "branch_tips": [[b.x, b.y] for b in si.branches]}
    except Exception as exc:  # noqa: BLE001 - a degenerate field (e.g. intact) must not stop the analysis
        out["split_obj"] = None
        out["split"] = {"error": f"{type(exc).__name__}: {exc}"}
    # nonlinear length: square of side H/2 around the tip, and the whole grid
    if tip.found:
        region = (tip.x - 0.25 * H, tip.x + 0.25 * H, tip.y - 0.25 * H, tip.y + 0.25 * H)
        out["ell"] = nonlinear_length(ux, uy, phi, params, h, region=region, x0=x0, y0=y0)
    else:
        out["ell"] = float("nan")
    out["ell_full"] = nonlinear_length(ux, uy, phi, params, h)
    # ε_yy(x, 0) ahead of the tip
    if tip.found:
        d, e = eps_yy_ahead(ux, uy, h, tip.x, 0.0, x0=x0, y0=y0, behind=1.0)
        x_right = x0 + (nx - 1) * h
        keep = d <= min(0.5 * H, x_right - tip.x)
        d, e = d[keep], e[keep]
        ahead = d >= 0.5
        strain = float(setup.strain)
        eps = {"x_minus_tip": d, "eps_yy": e, "far_field_strain": strain, "y": 0.0}
        if ahead.any():
            k = int(np.argmin(np.where(ahead, e, np.inf)))
            eps.update({"min": float(e[k]), "x_min": float(d[k]), "negative": bool(np.any(e[ahead] < 0))})
        else:
            eps.update({"min": float("nan"), "x_min": float("nan"), "negative": None})
        out["eps_yy"] = eps
    else:
        out["eps_yy"] = None
    # Γ0 + χ⁻¹ v ∫(∂_xφ)² over the tip's window |x − x_tip| ≤ 0.3H, once that has left the seed's end (whose
    # frozen step in φ would otherwise count; see dynfrac.setups.centered)
    out["Gamma_diss_snapshot"] = float("nan")
    if np.isfinite(v) and v > 0 and tip.found:
        x_lo = tip.x - DISS_WINDOW * H
        if x_lo >= setup.seed_end:
            region = (x_lo, tip.x + DISS_WINDOW * H, -np.inf, np.inf)
            out["Gamma_diss_snapshot"] = gamma_from_dissipation(phi, params, h, v, region=region, x0=x0, y0=y0)
    return out


def branch_switch_x(ts: dict, c_d: float, min_jump: float = 2.0) -> float:
    """x_tip (ξ, lab frame) at the first row where y_tip jumps by more than max(min_jump, 3 c_d Δt_row)
    from the previous row — a move no continuous tip makes, i.e. the leading front has switched to another
    branch; nan when none."""
    t, y, x = (np.asarray(ts[k], float) for k in ("t", "y_tip", "x_tip"))
    ok = np.isfinite(t) & np.isfinite(y) & np.isfinite(x)
    t, y, x = t[ok], y[ok], x[ok]
    if t.size < 2:
        return float("nan")
    jump = np.abs(np.diff(y)) > np.maximum(min_jump, 3.0 * c_d * np.diff(t))
    k = np.nonzero(jump)[0]
    return float(x[k[0] + 1]) if k.size else float("nan")


def path_measurements(ts: dict, split_x: float = float("nan"), window: float = SAVGOL_WINDOW):
    """``analyze_path`` of the time series' tip path (up to ``split_x`` when finite) and v_c.

    Speeds are the centred Savitzky–Golay derivative of x_tip(t) over ``window`` ξ/c_s
    (``diagnostics.tip.savgol_speed``; the run's trailing ``v`` column where the series is too short).
    v_c is the speed at the envelope onset (``onset_x_envelope``: where the amplitude starts to grow
    exponentially) when that is measured, else at the cycle onset; v_c_cycles is always the latter.
    """
    x = np.asarray(ts.get("x_tip", []), dtype=float)
    y = np.asarray(ts.get("y_tip", []), dtype=float)
    x_max = float(split_x) if np.isfinite(split_x) else None
    pa = analyze_path(x, y, x_max=x_max)
    d = pa.as_dict()
    t = np.asarray(ts.get("t", []), dtype=float)
    v = np.asarray(ts.get("v", []), dtype=float)
    if t.size:
        vs_ = savgol_speed(t, x, window)
        if np.isfinite(vs_).any():
            v = vs_
    vc = vs = vf = vcc = float("nan")
    m = np.isfinite(v) & np.isfinite(x)
    if pa.oscillating and t.size:
        vcc = onset_velocity(t[m], x[m], v[m], pa.onset_x, window=1.0)
        vc = vcc
    if np.isfinite(pa.onset_x_envelope) and t.size:  # measured growth: v_c whatever the classification
        vc = onset_velocity(t[m], x[m], v[m], pa.onset_x_envelope, window=1.0)
    d["v_c_cycles"] = vcc
    d["speed_window"] = float(window)
    if x_max is not None and t.size:
        # the fork of the φ = ½ contours lies ~3ξ past where the tip starts to deviate and slow down:
        # v_split is the approach speed SPLIT_LEAD before the fork, v_fork the speed at the fork
        vs = onset_velocity(t[m], x[m], v[m], x_max - SPLIT_LEAD, window=1.0)
        vf = onset_velocity(t[m], x[m], v[m], x_max, window=1.0)
    d["v_c"] = vc
    d["v_split"] = vs
    d["v_fork"] = vf
    return pa, d


def energy_measurements(ts: dict) -> dict | None:
    if not ts or len(ts["step"]) == 0 or "E_total" not in ts:
        return None
    cols = ("t", "T", "U", "dissipated", "E_total")
    first = {c: _f(ts[c][0]) for c in cols if c in ts}
    last = {c: _f(ts[c][-1]) for c in cols if c in ts}
    e0 = first.get("E_total", float("nan"))
    scale = max(abs(e0), 1e-300)
    return {"first": first, "last": last, "E_total_change": last.get("E_total", float("nan")) - e0,
            "E_total_relative_change": (last.get("E_total", float("nan")) - e0) / scale,
            "dissipated_final": last.get("dissipated", float("nan"))}


def _mean(a) -> float:
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else float("nan")


def gamma_series(ts: dict, Gamma0: float, window: float = VELOCITY_WINDOW) -> dict | None:
    """Per-row Γ estimates (μ ξ) from the centred setup's columns (None when the series has none).

    Returns arrays: ``v`` (the run's trailing-window speed), ``v_c`` (centred least-squares speed over
    ``window``, ``diagnostics.gamma.tip_speed``), ``Gamma_J`` (the column: J_b2/v), ``Gamma_diss``
    (Γ0 + χ⁻¹ v_c ∫(∂_xφ)², rescaled from the column's v to v_c), and per box k = 1, 2, 3
    ``Gamma_Jc{k}`` = (𝒥_k(v_c) − dE_bk/dt)/v_c, the J-integral with the non-steady term of the moving
    box removed (dE/dt: centred least-squares slope over ``window``; 𝒥_k(v_c) = J_bk + (v_c − v) Jc_bk).
    ``Gamma_E`` = [d(U − U_strain)/dt + d(dissipated)/dt] / d(x_tip − x_tip_left)/dt: the energy the model
    actually consumes per unit length of new crack (phase-field energy κ/2|∇φ|² + w e_c created plus the
    χ⁻¹(∂_tφ)² dissipated, both tips together, over the total growth of both tips; slopes as above). It
    assumes nothing about steadiness or about the wake's profile (the dissipation formula assumes the
    wake holds exactly Γ0 per unit length), but it is global: waves or damage away from the tips count.
    Rows with v_c ≤ 0.02 c_s or non-finite inputs are NaN.
    """
    need = ("t", "x_tip", "v", "Gamma_J", "Gamma_diss", "J_b1", "J_b2", "J_b3")
    if not ts or not all(c in ts for c in need) or len(ts["v"]) == 0:
        return None
    t = np.asarray(ts["t"], dtype=float)
    v = np.asarray(ts["v"], dtype=float)
    vc = tip_speed(t, np.asarray(ts["x_tip"], dtype=float), window)
    ok = np.isfinite(vc) & (vc > LOW_SPEED[0])
    vcs = np.where(ok, vc, np.nan)
    out = {"v": v, "v_c": vcs, "Gamma_J": np.asarray(ts["Gamma_J"], dtype=float)}
    out["Gamma_E"] = np.full_like(v, np.nan)
    if all(c in ts for c in ("U", "U_strain", "dissipated", "x_tip_left")):
        consumed = np.asarray(ts["U"], float) - np.asarray(ts["U_strain"], float) + np.asarray(ts["dissipated"], float)
        length = np.asarray(ts["x_tip"], float) - np.asarray(ts["x_tip_left"], float)
        fin = np.isfinite(consumed) & np.isfinite(length)
        if fin.sum() >= 3:
            with np.errstate(invalid="ignore", divide="ignore"):
                out["Gamma_E"][fin] = tip_speed(t[fin], consumed[fin], window) / tip_speed(t[fin], length[fin], window)
            out["Gamma_E"][~ok] = np.nan
    with np.errstate(invalid="ignore", divide="ignore"):
        gd = np.asarray(ts["Gamma_diss"], dtype=float)
        out["Gamma_diss"] = Gamma0 + (gd - Gamma0) * vcs / v
        for k in (1, 2, 3):
            J = np.asarray(ts[f"J_b{k}"], dtype=float)
            if f"Jc_b{k}" in ts and f"E_b{k}" in ts:
                C = np.asarray(ts[f"Jc_b{k}"], dtype=float)
                E = np.asarray(ts[f"E_b{k}"], dtype=float)
                dE = np.full_like(E, np.nan)
                fin = np.isfinite(E)
                if fin.sum() >= 3:
                    dE[fin] = tip_speed(t[fin], E[fin], window)
                    # a slope across missing rows is not a derivative: every row of the window must be finite
                    tol = 1e-9 * window
                    lo = np.searchsorted(t, t - 0.5 * window - tol, side="left")
                    hi = np.searchsorted(t, t + 0.5 * window + tol, side="right")
                    bad = np.concatenate([[0], np.cumsum(~fin)])
                    dE[bad[hi] - bad[lo] > 0] = np.nan
                Jv = J + (vcs - v) * C
                out[f"Gamma_Jc{k}"] = (Jv - dE) / vcs
            else:
                out[f"Gamma_Jc{k}"] = np.full_like(J, np.nan)
    return out


def _fit(v, g, vmax, min_span=MIN_FIT_SPAN):
    m = np.isfinite(v) & np.isfinite(g) & (v <= vmax)
    if m.sum() < 3 or np.ptp(v[m]) < min_span:  # an extrapolation from a narrow speed range means nothing
        return float("nan"), float("nan"), int(m.sum())
    slope, icpt = np.polyfit(v[m], g[m], 1)
    return float(icpt), float(slope), int(m.sum())


def gamma_measurements(ts: dict, Gamma0: float) -> dict | None:
    """Γ(v) from the centred setup's J columns (None when the series has none); see the module docstring."""
    gs = gamma_series(ts, Gamma0)
    if gs is None:
        return None
    x = np.asarray(ts["x_tip"], dtype=float)
    settled = np.isfinite(x) & (x - x[0] >= SKIP_DISTANCE)  # past the seed's start-up transient
    v = np.where(settled, gs["v"], np.nan)
    vc = np.where(settled, gs["v_c"], np.nan)
    gj = gs["Gamma_J"] / Gamma0
    gd = gs["Gamma_diss"] / Gamma0
    gc = {k: gs[f"Gamma_Jc{k}"] / Gamma0 for k in (1, 2, 3)}
    edges = np.arange(0.0, 1.0 + 1e-9, SPEED_BIN)
    vb, gjm, gjs, cj = bin_by_speed(v, gj, edges)
    vcb, gcm, gcs, cc = bin_by_speed(vc, gc[2], edges)
    _, gdm, gds, cd = bin_by_speed(vc, gd, edges)
    ge = gs["Gamma_E"] / Gamma0
    _, gem, ges, ce = bin_by_speed(vc, ge, edges)
    keep = (cj > 0) | (cd > 0) | (cc > 0)
    out = {"Gamma0": Gamma0, "bin_width": SPEED_BIN, "skip_distance": SKIP_DISTANCE,
           "n_rows": int(np.isfinite(vc).sum()),
           "bins": {"v": vb[keep], "Gamma_J_over_Gamma0": gjm[keep], "Gamma_J_std": gjs[keep], "n_J": cj[keep],
                    "v_c": vcb[keep], "Gamma_Jc_over_Gamma0": gcm[keep], "Gamma_Jc_std": gcs[keep],
                    "n_Jc": cc[keep], "Gamma_diss_over_Gamma0": gdm[keep], "Gamma_diss_std": gds[keep],
                    "n_diss": cd[keep], "Gamma_E_over_Gamma0": gem[keep], "Gamma_E_std": ges[keep],
                    "n_E": ce[keep]}}
    j = [np.asarray(ts[f"J_b{k}"], dtype=float) for k in (1, 2, 3)]
    ok = np.isfinite(v) & (v > LOW_SPEED[0]) & np.isfinite(j[0]) & np.isfinite(j[1]) & np.isfinite(j[2]) & (j[1] != 0)
    okc = np.isfinite(vc) & np.isfinite(gc[1]) & np.isfinite(gc[2]) & np.isfinite(gc[3])
    out["b_independence"] = {"n": int(ok.sum()),
                             "J_b1_over_J_b2": _mean(j[0][ok] / j[1][ok]), "J_b3_over_J_b2": _mean(j[2][ok] / j[1][ok]),
                             "n_corrected": int(okc.sum()),
                             "Jc_b1_over_Jc_b2": _mean(gc[1][okc] / gc[2][okc]),
                             "Jc_b3_over_Jc_b2": _mean(gc[3][okc] / gc[2][okc]),
                             "max_abs_Jc_spread": float(np.max(np.abs(np.stack([gc[1][okc], gc[3][okc]]) / gc[2][okc]
                                                                      - 1.0))) if okc.any() else float("nan")}
    lo = (v > LOW_SPEED[0]) & (v <= LOW_SPEED[1])
    loc = (vc > LOW_SPEED[0]) & (vc <= LOW_SPEED[1])
    icpt, slope, nfit = _fit(vc, gc[2], INTERCEPT_SPEED)
    out["low_speed"] = {"v_range": list(LOW_SPEED), "n": int((lo & np.isfinite(gj)).sum()),
                        "mean_Gamma_J_over_Gamma0": _mean(gj[lo]),
                        "n_corrected": int((loc & np.isfinite(gc[2])).sum()),
                        "mean_Gamma_Jc_over_Gamma0": {f"b{k}": _mean(gc[k][loc]) for k in (1, 2, 3)},
                        "mean_Gamma_diss_over_Gamma0": _mean(gd[loc]),
                        "mean_Gamma_E_over_Gamma0": _mean(ge[loc]),
                        "v_c_mean": _mean(vc[loc & np.isfinite(gc[2])]),
                        "fit_v_max": INTERCEPT_SPEED, "n_fit": nfit,
                        "intercept_Gamma_Jc_over_Gamma0": icpt, "slope": slope}
    ag = np.isfinite(gj) & np.isfinite(gd) & (v >= AGREEMENT_SPEED)
    agc = np.isfinite(gc[2]) & np.isfinite(gd) & (vc >= AGREEMENT_SPEED)
    out["agreement"] = {"v_min": AGREEMENT_SPEED, "n": int(ag.sum()),
                        "mean_Gamma_J_over_Gamma_diss": _mean(gj[ag] / gd[ag]),
                        "n_corrected": int(agc.sum()),
                        "mean_Gamma_Jc_over_Gamma_diss": _mean(gc[2][agc] / gd[agc]),
                        "max_abs_Gamma_Jc_over_Gamma_diss_minus_1":
                            float(np.max(np.abs(gc[2][agc] / gd[agc] - 1.0))) if agc.any() else float("nan")}
    age = np.isfinite(gc[2]) & np.isfinite(ge) & (vc >= AGREEMENT_SPEED)
    out["agreement"].update({"n_E": int(age.sum()), "mean_Gamma_Jc_over_Gamma_E": _mean(gc[2][age] / ge[age]),
                             "mean_Gamma_diss_over_Gamma_E": _mean(gd[age] / ge[age])})
    return out


# ------------------------------------------------------------------ figures
from .plots import _plt, _save  # noqa: E402  (the figures' one matplotlib set-up and save)


def figure_tip_path(ts, path_info, out: Path, title=""):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.2))
    x, y = np.asarray(ts["x_tip"], float), np.asarray(ts["y_tip"], float)
    ax.plot(x, y, "k-", lw=1.0, label="tip path")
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


def figure_eps_yy(eps, v, out: Path, title=""):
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


def figure_energy(ts, out: Path, title=""):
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


def figure_gamma(ts, gamma, out: Path, title=""):
    """Γ/Γ0 against v/c_s: every settled row (dots) and the speed-bin means (lines)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    G0 = gamma["Gamma0"]
    gs = gamma_series(ts, G0)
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


# ------------------------------------------------------------------ driver
def analyze_run(run_dir, *, figures: bool = True, speed_window: float = SAVGOL_WINDOW) -> dict:
    """Recompute the measurements of ``run_dir``; store them in summary.json["analysis"]; return the summary.

    See the module docstring for what ``"analysis"`` holds. ``speed_window``: the Savitzky–Golay window
    (ξ/c_s) of the analysis speeds.
    """
    from .setups import build_setup

    rd = RunDirectory(run_dir)
    cfg = rd.load_config()
    params = cfg.model_params()
    setup = build_setup(cfg)
    ts = _timeseries(rd)
    n = len(ts["step"]) if ts else 0
    an: dict = {"setup": setup.name, "rows": n}
    if n:
        xt = np.asarray(ts["x_tip"], float)
        vv = np.asarray(ts["v"], float)
        vm = np.where(np.asarray(ts["t"], float) > TRANSIENT_TIME, vv, np.nan)  # as the run's own v_max
        from .model.waves import far_field_speeds

        try:
            waves = far_field_speeds(params.energy, float(setup.strain), params.j_min)
        except (ValueError, ArithmeticError):
            waves = {}
        sp = speed_report(np.asarray(ts["t"], float), xt, window=speed_window, spacing=setup.grid.spacing,
                          transient=TRANSIENT_TIME,
                          limits={k: waves.get(k) for k in ("c_R_prestretched", "c_s_prestretched")})
        sp.update({k: waves.get(k) for k in ("c_R_prestretched", "c_s_prestretched", "c_d_prestretched")})
        an["speeds"] = sp
        an["warnings"] = list(sp["warnings"])
        # v_max: the centred smoothed speed (the run's trailing one, which shows the stick–slip spikes, apart)
        v_max_s = sp["v_max"] if np.isfinite(sp["v_max"]) else (float(np.nanmax(vm)) if np.isfinite(vm).any()
                                                               else None)
        an["tip_series"] = {"t_end": _f(ts["t"][-1]), "x_tip_end": _f(xt[-1]), "y_tip_end": _f(ts["y_tip"][-1]),
                            "v_end": sp["v_end"] if np.isfinite(sp["v_end"]) else _f(vv[-1]), "v_max": v_max_s,
                            "v_end_trailing": _f(vv[-1]),
                            "v_max_trailing": float(np.nanmax(vm)) if np.isfinite(vm).any() else None,
                            "speed_window": float(speed_window),
                            "d_over_H_end": _f(ts["d_over_H"][-1]) if "d_over_H" in ts else None}
    snap = latest_snapshot(rd.path)
    meas = None
    if snap is not None:
        t_snap = snap["t"] if "t" in snap else Clock(cfg.time.dt).at(snap["step"])  # a checkpoint: t of its step
        v_snap = _value_at_step(ts, "v", snap["step"])
        an["source"] = {"kind": snap["kind"], "step": snap["step"], "t": t_snap, "v": v_snap, "x0": snap["x0"]}
        meas = snapshot_measurements(snap["arrays"], snap["x0"], setup, params, v_snap)
        an["tip"] = meas["tip"]
        an["split"] = meas["split"]
        an["ell"] = meas["ell"]
        an["ell_full"] = meas["ell_full"]
        an["eps_yy"] = meas["eps_yy"]
    else:
        an["source"] = None
        for k in ("tip", "split", "ell", "ell_full", "eps_yy"):
            an[k] = None
    # path and crack state
    split_obj = meas["split_obj"] if meas is not None else None
    split_x = split_obj.split_x if (split_obj is not None and split_obj.split) else float("nan")
    # a branch switch in the tip path: the leading front jumps sideways farther between two rows than
    # c_d allows — a split whose branches have left the crack line (e.g. run off to a grip) even when the
    # final snapshot holds one branch only
    switch_x = branch_switch_x(ts, params.c_d) if n else float("nan")
    an["branch_switch_x"] = switch_x if np.isfinite(switch_x) else None
    split_for_state = split_obj
    if np.isfinite(switch_x) and not (split_obj is not None and split_obj.split):
        split_x, split_for_state = switch_x, switch_x
    if n:
        pa, pd = path_measurements(ts, split_x, speed_window)
        an["path"] = pd
        state, q = classify(pa, split_for_state)
        an["state"] = state
        an["state_from"] = "path+snapshot" if split_obj is not None else "path"
        an["state_quantities"] = q
    else:
        pa = None
        an["path"] = None
        an["state"] = None
        an["state_from"] = None
    an["energy"] = energy_measurements(ts)
    gamma = gamma_measurements(ts, params.Gamma0) if setup.measures_gamma else None
    if gamma is None:
        gamma = {}
    gamma["Gamma_diss_snapshot"] = meas["Gamma_diss_snapshot"] if meas is not None else float("nan")
    an["gamma"] = gamma
    # figures
    written = []
    if figures:
        rd.figures.mkdir(parents=True, exist_ok=True)
        title = f"{setup.name}: {params.energy}, {params.degradation}, β = {params.beta:g}, " \
                f"$\\mathcal{{W}}/\\Gamma_0$ = {setup.w_over_gamma0:.3g}, H = {setup.height:g}"
        jobs = []
        if n >= 2:
            jobs.append(("tip_path.png", lambda p: figure_tip_path(ts, an["path"], p, title)))
            jobs.append(("energy.png", lambda p: figure_energy(ts, p, title)))
        if an.get("eps_yy"):
            jobs.append(("eps_yy.png", lambda p: figure_eps_yy(an["eps_yy"], _f(an["source"]["v"]), p, title)))
        if "bins" in gamma and len(gamma["bins"]["v"]):
            jobs.append(("gamma_v.png", lambda p: figure_gamma(ts, gamma, p, title)))
        for name, fn in jobs:
            try:
                fn(rd.figures / name)
                written.append(name)
            except Exception as exc:  # noqa: BLE001 - figures never lose the numbers
                an.setdefault("figure_errors", {})[name] = f"{type(exc).__name__}: {exc}"
    an["figures"] = written
    summary = rd.read_summary() if rd.summary.is_file() else None
    if not isinstance(summary, dict):
        summary = {}
    summary["analysis"] = json_safe(an)
    atomic_write_json(rd.summary, summary)
    return json.loads(json.dumps(summary))
