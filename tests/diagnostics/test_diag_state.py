"""Classification into the paper's four crack states (Fig. 7c–f) on synthetic paths and φ fields."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from dynfrac.diagnostics.branches import find_branches, split_info
from dynfrac.diagnostics.oscillation import analyze_path
from dynfrac.diagnostics.state import STATES, classify

H = 0.2


def _phi_along(path_x, path_y, branches=(), *, height=40.0, w=1.0):
    """φ = tanh(d/w), d the distance to the polyline (path_x, path_y) and to optional straight branches
    ((x_s, y_s, angle_deg, length), …)."""
    x = np.arange(path_x[0] - 5.0, path_x[-1] + 45.0 + H / 2, H)
    y = np.arange(-height / 2, height / 2 + H / 2, H)
    X, Y = np.meshgrid(x, y)
    pts = np.column_stack([path_x, path_y])
    segs = [(pts[k], pts[k + 1]) for k in range(len(pts) - 1)]
    for xs, ys, ang, L in branches:
        t = np.radians(ang)
        segs.append((np.array([xs, ys]), np.array([xs + L * np.cos(t), ys + L * np.sin(t)])))
    # the segments sampled every 0.02 ξ; distance to the nearest sample (error < 1e-4 ξ at d ~ 1)
    dense = np.concatenate([a + np.linspace(0, 1, int(np.hypot(*(b - a)) / 0.02) + 2)[:, None] * (b - a)
                            for a, b in segs])
    d, _ = cKDTree(dense).query(np.column_stack([X.ravel(), Y.ravel()]), distance_upper_bound=5.0 * w)
    d = np.minimum(d, 5.0 * w).reshape(X.shape)  # tanh(5) = 1 − 9e−5
    return np.tanh(d / w), x[0], y[0]


def _path(kind, rng):
    x = np.linspace(0.0, 200.0, 1501)
    noise = 1e-3 * rng.standard_normal(x.size)
    if kind == "straight":
        return x, noise
    return x, np.where(x > 40.0, 0.8 * np.sin(2 * np.pi * (x - 40.0) / 13.0), 0.0) + noise


def test_four_states():
    rng = np.random.default_rng(0)
    xs, ys = _path("straight", rng)
    xo, yo = _path("oscillating", rng)
    pa_straight, pa_osc = analyze_path(xs, ys), analyze_path(xo, yo)

    # straight: a straight φ band, no split
    phi, x0, y0 = _phi_along(xs[::100], ys[::100])
    state, q = classify(pa_straight, split_info(phi, H, x0, y0))
    assert state == "straight" and not q["split"] and not q["oscillating"]

    # oscillatory: the oscillating path as a φ band, no split
    phi, x0, y0 = _phi_along(xo[::10], yo[::10])
    info = split_info(phi, H, x0, y0)
    assert not info.split
    state, q = classify(pa_osc, info)
    assert state == "oscillatory"
    assert q["wavelength"] == pytest.approx(13.0, rel=0.02) and q["amplitude"] == pytest.approx(0.8, rel=0.02)

    # straight → tip-split (symmetric, Fig. 7f)
    phi, x0, y0 = _phi_along(xs[::100], ys[::100], [(200.0, 0.0, 24.0, 35.0), (200.0, 0.0, -24.0, 35.0)])
    info = split_info(phi, H, x0, y0)
    state, q = classify(pa_straight, info)
    assert state == "tip-split" and q["symmetric"] and q["half_angle"] == pytest.approx(24.0, abs=1.0)

    # oscillatory → tip-split (asymmetric side branch, Fig. 7e)
    end = (xo[-1], yo[-1])
    phi, x0, y0 = _phi_along(xo[::10], yo[::10], [(end[0], end[1], 5.0, 35.0), (end[0], end[1], 40.0, 35.0)])
    info = split_info(phi, H, x0, y0)
    state, q = classify(pa_osc, info)
    assert state == "tip-split-after-oscillation"
    assert q["cycles_before_split"] >= 10 and not q["symmetric"]
    assert state in STATES


def test_oscillation_after_split_point_does_not_count():
    rng = np.random.default_rng(4)
    x, y = _path("oscillating", rng)  # oscillates from x = 40
    pa = analyze_path(x, y)
    assert classify(pa, 30.0)[0] == "tip-split"  # split before the oscillation began
    assert classify(pa, 150.0)[0] == "tip-split-after-oscillation"
    assert classify(pa, 40.0 + 13.0 * 0.5)[0] == "tip-split"  # no full cycle before the split
    assert classify(pa, float("nan"))[0] == "oscillatory"
    assert classify(pa, None)[0] == "oscillatory"


def test_accepts_branch_list():
    rng = np.random.default_rng(2)
    xs, ys = _path("straight", rng)
    phi, x0, y0 = _phi_along(xs[::100], ys[::100], [(200.0, 0.0, 30.0, 30.0), (200.0, 0.0, -30.0, 30.0)])
    br = find_branches(phi, H, x0, y0)
    state, q = classify(analyze_path(xs, ys), br)
    assert state == "tip-split" and q["n_branches"] == 2
    assert q["split_x"] == pytest.approx(200.0, abs=5.0)


def test_rejects_unknown_split_type():
    with pytest.raises(TypeError):
        classify(analyze_path(np.linspace(0, 10, 50), np.zeros(50)), "yes")
