"""The human summary of ``dynfrac analyze RUN``: at most :data:`MAX_LINES` lines from summary.json.

``summary_lines(summary, run)`` reads what :func:`dynfrac.analysis.analyze_run` returns (the run's
summary.json with the ``"analysis"`` key) and never raises for a missing or null value: a measurement
that could not be made is printed as ``–``. ``dynfrac analyze RUN --json`` prints the full
``"analysis"`` instead.
"""
from __future__ import annotations

import math

MAX_LINES = 15
NA = "–"


def _get(d, *keys):
    for k in keys:
        if not isinstance(d, dict):
            return None
        d = d.get(k)
    return d


def _num(x, fmt: str = ".3g", unit: str = "") -> str:
    """``x`` formatted, or ``–`` when missing or not finite."""
    if isinstance(x, bool) or x is None:
        return NA
    try:
        x = float(x)
    except (TypeError, ValueError):
        return NA
    if not math.isfinite(x):
        return NA
    return f"{x:{fmt}}{unit}"


def _yes(x) -> str:
    return NA if x is None else ("yes" if x else "no")


def summary_lines(summary: dict, run: str = "RUN") -> list[str]:
    """The ≤ MAX_LINES-line summary of an analysed run (``summary``: summary.json with ``"analysis"``)."""
    an = summary.get("analysis") if isinstance(summary.get("analysis"), dict) else {}
    setup = summary.get("setup") if isinstance(summary.get("setup"), dict) else {}
    model = summary.get("model") if isinstance(summary.get("model"), dict) else {}
    lines = []
    # 1. what was run
    what = [str(setup.get("kind") or an.get("setup") or "?")]
    if model:
        what.append(f"{model.get('energy', '?')} energy, {model.get('degradation', '?')} degradation, "
                    f"β = {_num(model.get('beta'), 'g')}")
    if setup:
        what.append(f"W/Γ0 = {_num(setup.get('W_over_Gamma0'), '.3g')}, H = {_num(setup.get('height'), 'g')} ξ, "
                    f"W = {_num(setup.get('width'), 'g')} ξ")
    lines.append(f"{run}: " + "; ".join(what))
    # 2. how far it got
    ts = an.get("tip_series") or {}
    status = summary.get("status")
    if status:
        lines.append(f"run: {status} ({summary.get('reason') or 'no reason recorded'}) at step {summary.get('step')}, "
                     f"t = {_num(summary.get('t'), '.4g')} ξ/c_s, d/H = {_num(summary.get('d_over_H'), '.3f')}")
    else:
        lines.append(f"run: no summary yet (still running or killed); time series to t = {_num(ts.get('t_end'), '.4g')}"
                     f" ξ/c_s, d/H = {_num(ts.get('d_over_H_end'), '.3f')}, {an.get('rows', 0)} rows")
    # 3. state
    lines.append(f"state: {an.get('state') or NA}" + (f" (from {an['state_from']})" if an.get("state_from") else ""))
    # 4. speeds
    path = an.get("path") or {}
    lines.append(f"speed: v_max = {_num(ts.get('v_max'), '.3f')} c_s, v_end = {_num(ts.get('v_end'), '.3f')} c_s, "
                 f"v_c (onset) = {_num(path.get('v_c'), '.3f')}, v_split = {_num(path.get('v_split'), '.3f')}, "
                 f"v_fork = {_num(path.get('v_fork'), '.3f')}")
    # 5. path oscillation
    lines.append(f"path: oscillating {_yes(path.get('oscillating'))}; λ = {_num(path.get('wavelength'), '.3g', ' ξ')}, "
                 f"A = {_num(path.get('amplitude'), '.3g', ' ξ')}, cycles {path.get('n_cycles', NA)}, "
                 f"onset x = {_num(path.get('onset_x'), '.4g', ' ξ')}")
    # 6. split
    sp = an.get("split") or {}
    if sp.get("error"):
        lines.append(f"split: not measured ({sp['error']})")
    elif sp.get("split"):
        lines.append(f"split: yes at x = {_num(sp.get('split_x'), '.4g')} ξ, y = {_num(sp.get('split_y'), '.3g')} ξ, "
                     f"{sp.get('n_branches')} branches, half-angle = {_num(sp.get('half_angle'), '.1f', '°')}, "
                     f"symmetric {_yes(sp.get('symmetric'))}")
    else:
        lines.append(f"split: {'no' if sp else NA} (half-angle {NA})")
    # 7. Γ
    g = an.get("gamma") or {}
    gamma0 = g.get("Gamma0", model.get("Gamma0"))
    gl = f"Γ: Γ0 = {_num(gamma0, '.4g', ' μξ')}, Γ_diss (snapshot)/Γ0 = "
    gd = g.get("Gamma_diss_snapshot")
    gl += _num(float(gd) / float(gamma0), '.3f') if _num(gd) != NA and _num(gamma0) != NA and gamma0 else NA
    low = g.get("low_speed") or {}
    if low:
        vr = low.get("v_range") if isinstance(low.get("v_range"), list) else []
        gl += (f", Γ_Jc/Γ0 (v ≤ {_num(vr[-1] if vr else None, 'g')} c_s) = "
               f"{_num(_get(low, 'mean_Gamma_Jc_over_Gamma0', 'b2'), '.3f')}, v→0 intercept = "
               f"{_num(low.get('intercept_Gamma_Jc_over_Gamma0'), '.3f')}")
    bins = g.get("bins") or {}
    if bins.get("v"):
        gl += f", Γ(v) in {len(bins['v'])} speed bins"
    lines.append(gl)
    # 8. ℓ
    lines.append(f"ℓ (nonlinear length): {_num(an.get('ell'), '.3g', ' ξ')} near the tip, "
                 f"{_num(an.get('ell_full'), '.3g', ' ξ')} over the grid")
    # 9. ε_yy ahead
    ey = an.get("eps_yy") or {}
    if ey:
        lines.append(f"ε_yy ahead of the tip: min {_num(ey.get('min'), '.3g')} at {_num(ey.get('x_min'), '.3g')} ξ "
                     f"(far field {_num(ey.get('far_field_strain'), '.3g')}), negative {_yes(ey.get('negative'))}")
    # 10. energy
    en = an.get("energy") or {}
    if en:
        rel = en.get("E_total_relative_change")
        lines.append(f"energy: E_total changed {_num(100 * rel if _num(rel) != NA else None, '+.2f', ' %')} "
                     f"over the run, dissipated {_num(en.get('dissipated_final'), '.4g')} μξ²")
    # 11. snapshot, figures, pointer to the rest
    src = an.get("source") or {}
    lines.append(f"measured on: {src.get('kind', 'no snapshot')}" +
                 (f" at step {src.get('step')}, t = {_num(src.get('t'), '.4g')} ξ/c_s" if src else ""))
    figs = an.get("figures") or []
    if figs:
        lines.append(f"figures: {', '.join(figs)} in {run}/figures")
    lines.append(f"all numbers: dynfrac analyze {run} --json (also in {run}/summary.json under \"analysis\")")
    return lines[:MAX_LINES]
