"""Recompute every crack measurement of a run directory without re-running it.

``analyze_run(run_dir)`` reads what a run wrote (config.toml, timeseries.csv,
fields.zarr, checkpoints/) and stores the measurements in summary.json under
the key ``"analysis"`` (an atomic rewrite that keeps every other key), and
writes figures into ``run_dir/figures``. It is a pure function of the saved
data: calling it twice gives the same ``"analysis"`` and the same figure
files. It works on runs of both setups (strip, centered), on runs that stopped
early (a few rows, no snapshot, no summary yet), and never raises for missing
optional data: a measurement that cannot be made is ``null``.

This module only orchestrates: the run directory is read by ``dynfrac.io.rundata``, the measurements are
``diagnostics.fields.snapshot_measurements`` (one snapshot), ``diagnostics.oscillation.path_measurements``
and ``diagnostics.branches.branch_switch_x`` (the tip path), ``diagnostics.gamma.gamma_measurements`` (Γ(v)),
and the figures are drawn by ``dynfrac.plots``.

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
  ``diagnostics.oscillation.SPLIT_LEAD`` (5 ξ) short of the split point — the fork of the φ = ½ contours lies ~3 ξ past where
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
- ``gamma`` (centred runs, from the J columns of the time series; ``diagnostics.gamma.gamma_from_timeseries``
  gives the per-row values, and that module holds the constants named here): four estimates of Γ(v) of
  the right tip, on the rows after the tip has moved ``SKIP_DISTANCE`` (2 ξ) from its seed (the seed's start-up transient):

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
  energy_totals.png (T, U, dissipated, their sum against t; the run's own energy.png, the budget as changes, is kept), gamma_v.png (Γ/Γ0 against v/c_s, centred runs).
"""
from __future__ import annotations

import json

import numpy as np

from .diagnostics.branches import branch_switch_x
from .diagnostics.fields import snapshot_measurements
from .diagnostics.gamma import gamma_measurements
from .diagnostics.oscillation import path_measurements
from .diagnostics.state import classify
from .diagnostics.tip import SAVGOL_WINDOW, TRANSIENT_TIME, speed_report
from .io import RunDirectory, atomic_write_json
from .io.atomic import json_safe  # noqa: F401  (re-exported: validation scripts use dynfrac.analysis.json_safe)
from .io.rundata import latest_snapshot, run_timeseries, value_at_step
from .kernels.common import Clock
from .plots import energy_totals_figure, eps_yy_figure, gamma_v_figure, tip_path_figure


# ------------------------------------------------------------------ JSON safety
def _f(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


# ------------------------------------------------------------------ measurements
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
    ts = run_timeseries(rd)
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
        v_snap = value_at_step(ts, "v", snap["step"])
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
            jobs.append(("tip_path.png", lambda p: tip_path_figure(ts, an["path"], p, title)))
            jobs.append(("energy_totals.png", lambda p: energy_totals_figure(ts, p, title)))
        if an.get("eps_yy"):
            jobs.append(("eps_yy.png", lambda p: eps_yy_figure(an["eps_yy"], _f(an["source"]["v"]), p, title)))
        if "bins" in gamma and len(gamma["bins"]["v"]):
            jobs.append(("gamma_v.png", lambda p: gamma_v_figure(ts, gamma, p, title)))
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
