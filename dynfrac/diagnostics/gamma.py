"""Γ(v) curves from time series (paper Fig. 5a).

Units: time ξ/c_s, x ξ, speed c_s, 𝒥 μ ξ c_s, Γ μ ξ.
"""
from __future__ import annotations

import numpy as np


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


def gamma_series(j_values, speeds, *, min_speed: float = 0.05) -> np.ndarray:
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
