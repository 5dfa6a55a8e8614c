"""Crack-tip tracking: the most advanced point of the φ = ½ contour.

Pure functions of a φ field. Lengths in ξ. ``x0`` is the x of column 0 (the
treadmill shifts it), ``y0`` the y of row 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Tip:
    """Tip position (ξ); ``row`` is the grid row holding the most advanced crossing."""

    x: float
    y: float
    row: int
    found: bool = True


def row_fronts(phi: np.ndarray, level: float = 0.5) -> np.ndarray:
    """Sub-grid x index (in columns) of the rightmost φ<level → φ≥level crossing per row; −inf if none.

    For each row, the rightmost node with φ < level is found and the crossing
    placed by linear interpolation towards its right neighbour.
    """
    ny, nx = phi.shape
    below = phi < level
    any_below = below.any(axis=1)
    # index of the last True per row
    last = nx - 1 - np.argmax(below[:, ::-1], axis=1)
    out = np.full(ny, -np.inf)
    rows = np.nonzero(any_below)[0]
    for j in rows:
        i = last[j]
        if i >= nx - 1:
            out[j] = float(nx - 1)
            continue
        a, b = float(phi[j, i]), float(phi[j, i + 1])
        frac = (level - a) / (b - a) if b != a else 0.0
        out[j] = i + min(max(frac, 0.0), 1.0)
    return out


def locate_tip(phi: np.ndarray, spacing: float, x0: float = 0.0, y0: float = 0.0, level: float = 0.5) -> Tip:
    """The most advanced point of the φ = level contour, refined sub-grid in x and y.

    x: the rightmost row crossing, refined by the vertex of the parabola
    through it and its two neighbouring rows' crossings (which also gives y);
    a mirror-symmetric field gives y exactly on the symmetry row.
    """
    fr = row_fronts(phi, level)
    if not np.isfinite(fr).any():
        return Tip(np.nan, np.nan, -1, False)
    j = int(np.argmax(fr))
    xm = fr[j]
    dy = 0.0
    xv = xm
    if 0 < j < len(fr) - 1 and np.isfinite(fr[j - 1]) and np.isfinite(fr[j + 1]):
        a, c = fr[j - 1], fr[j + 1]
        curv = a - 2.0 * xm + c
        if curv < 0.0:
            dy = 0.5 * (a - c) / curv
            dy = min(max(dy, -0.5), 0.5)
            xv = xm - 0.25 * (a - c) * dy
    return Tip(x0 + xv * spacing, y0 + (j + dy) * spacing, j, True)


def smoothed_velocity(t: np.ndarray, x: np.ndarray, window: float) -> float:
    """Tip speed: least-squares slope of x(t) over the samples with t ≥ t_last − window.

    Returns nan with fewer than 3 samples in the window.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.size < 3:
        return float("nan")
    m = t >= t[-1] - window - 1e-12
    if m.sum() < 3:
        m = np.zeros_like(m)
        m[-3:] = True
    tt, xx = t[m], x[m]
    tt = tt - tt.mean()
    den = float(np.dot(tt, tt))
    if den == 0.0:
        return float("nan")
    return float(np.dot(tt, xx - xx.mean()) / den)
