"""Γ(v) curves from time series (paper Fig. 5a).

``gamma_from_J`` is the plain ratio Γ = 𝒥/|v| of two arrays; ``gamma_from_timeseries`` gives the per-row Γ
estimates of a centred run's time series (its J, E_b, Jc_b and energy columns) and ``gamma_measurements``
their statistics (speed bins, box independence, low-speed intercept, agreement between estimators), which
``dynfrac.analysis.analyze_run`` stores as summary.json["analysis"]["gamma"].

Units: time ξ/c_s, x ξ, speed c_s, 𝒥 μ ξ c_s, Γ μ ξ.
"""
from __future__ import annotations

import numpy as np

from .tip import VELOCITY_WINDOW

SPEED_BIN = 0.05
LOW_SPEED = (0.02, 0.3)  # c_s: the "slow crack" window
INTERCEPT_SPEED = 0.5  # c_s: Γ_Jc(v) is fitted linearly for v ≤ this and extrapolated to v = 0 …
MIN_FIT_SPAN = 0.15  # c_s: … when the fitted speeds span at least this much
SKIP_DISTANCE = 2.0  # ξ: Γ statistics skip rows before the tip has left its seed position by this much
AGREEMENT_SPEED = 0.3


def tip_speed(t, x, window: float) -> np.ndarray:
    """Smoothed tip speed at every sample: least-squares slope of x(t) over |t' − t| ≤ window/2.

    Samples with fewer than 3 points in their window get nan.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    out = np.full(t.shape, np.nan)
    tol = 1e-9 * window  # so that a uniformly sampled window is symmetric despite rounding
    lo = np.searchsorted(t, t - 0.5 * window - tol, side="left")
    hi = np.searchsorted(t, t + 0.5 * window + tol, side="right")
    for k in range(t.size):
        tt, xx = t[lo[k]:hi[k]], x[lo[k]:hi[k]]
        if tt.size < 3:
            continue
        tt = tt - tt.mean()
        den = float(np.dot(tt, tt))
        if den > 0:
            out[k] = float(np.dot(tt, xx - xx.mean()) / den)
    return out


def gamma_from_J(j_values, speeds, *, min_speed: float = 0.05) -> np.ndarray:
    """Γ = 𝒥/|v| per sample; nan where |v| < ``min_speed`` (the ratio is ill-conditioned at rest)."""
    j = np.asarray(j_values, dtype=float)
    v = np.abs(np.asarray(speeds, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(v >= min_speed, j / v, np.nan)


def bin_by_speed(speeds, gamma, edges):
    """Mean, standard deviation and count of Γ in speed bins (nan-aware).

    Returns (v_centre, gamma_mean, gamma_std, counts), with v_centre the mean speed of each bin's samples
    (the bin midpoint for an empty bin).
    """
    v = np.asarray(speeds, dtype=float)
    g = np.asarray(gamma, dtype=float)
    edges = np.asarray(edges, dtype=float)
    ok = np.isfinite(v) & np.isfinite(g)
    v, g = v[ok], g[ok]
    idx = np.digitize(v, edges) - 1
    nb = edges.size - 1
    vc, gm, gs = (np.full(nb, np.nan) for _ in range(3))
    cnt = np.zeros(nb, dtype=int)
    for b in range(nb):
        m = idx == b
        cnt[b] = int(m.sum())
        if cnt[b]:
            vc[b], gm[b], gs[b] = v[m].mean(), g[m].mean(), g[m].std()
        else:
            vc[b] = 0.5 * (edges[b] + edges[b + 1])
    return vc, gm, gs, cnt


def _mean(a) -> float:
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else float("nan")


def gamma_from_timeseries(ts: dict, Gamma0: float, window: float = VELOCITY_WINDOW) -> dict | None:
    """Per-row Γ estimates (μ ξ) from the centred setup's columns (None when the series has none).

    Returns arrays: ``v`` (the run's trailing-window speed), ``v_c`` (centred least-squares speed over
    ``window``, ``tip_speed``), ``Gamma_J`` (the column: J_b2/v), ``Gamma_diss``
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
    """Γ(v) from the centred setup's J columns (None when the series has none): summary.json["analysis"]["gamma"]
    less Gamma_diss_snapshot (see ``dynfrac.analysis``'s module docstring)."""
    gs = gamma_from_timeseries(ts, Gamma0)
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
