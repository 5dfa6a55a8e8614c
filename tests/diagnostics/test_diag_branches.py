"""Tip-splitting detection on synthetic Y-shaped φ fields (Δ = 0.2 ξ, band width ~1 ξ)."""
import numpy as np
import pytest

from dynfrac.diagnostics.branches import branch_half_angle, find_branches, split_info
from dynfrac.diagnostics.tip import locate_tip

H = 0.2


def _seg_dist(X, Y, ax, ay, bx, by):
    dx, dy = bx - ax, by - ay
    t = np.clip(((X - ax) * dx + (Y - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    return np.hypot(X - ax - t * dx, Y - ay - t * dy)


def y_field(th_up, th_lo, *, xs=30.0, length=40.0, width=90.0, height=60.0, w=1.0, x0=0.0, y_split=0.0,
            parent_angle=0.0):
    """φ = tanh(d/w), d the distance to a parent segment ending at (xs, y_split) and two branch segments.

    Angles in degrees relative to the parent direction (itself at ``parent_angle`` from +x).
    """
    nx, ny = int(round(width / H)) + 1, int(round(height / H)) + 1
    x = x0 + np.arange(nx) * H
    y = np.arange(ny) * H - height / 2
    X, Y = np.meshgrid(x, y)
    pa = np.radians(parent_angle)
    L0 = xs - x0 + 5.0
    d = _seg_dist(X, Y, xs - L0 * np.cos(pa), y_split - L0 * np.sin(pa), xs, y_split)
    for th in (th_up, th_lo):
        if th is None:
            continue
        t = np.radians(th) + pa
        d = np.minimum(d, _seg_dist(X, Y, xs, y_split, xs + length * np.cos(t), y_split + length * np.sin(t)))
    return np.tanh(d / w), x0, -height / 2


@pytest.mark.parametrize("theta", [15.0, 24.0, 35.0])
def test_symmetric_half_angle_recovered(theta):
    phi, x0, y0 = y_field(theta, -theta)
    half, sym, angles = branch_half_angle(phi, H, (5.0, 30.0), x0=x0, y0=y0)
    assert half == pytest.approx(theta, abs=1.0)
    assert sym
    assert angles[0] == pytest.approx(-theta, abs=1.0) and angles[1] == pytest.approx(theta, abs=1.0)


def test_asymmetric_split_detected():
    phi, x0, y0 = y_field(20.0, -28.0)
    half, sym, angles = branch_half_angle(phi, H, (5.0, 30.0), x0=x0, y0=y0)
    assert not sym
    assert half == pytest.approx(24.0, abs=1.0)
    assert angles[0] == pytest.approx(-28.0, abs=1.0) and angles[1] == pytest.approx(20.0, abs=1.0)


def test_side_branch_from_straight_continuing_crack():
    # asymmetric splitting as emission of a side branch: one branch continues straight (0°), one at 40°
    phi, x0, y0 = y_field(40.0, 0.0)
    half, sym, angles = branch_half_angle(phi, H, (5.0, 30.0), x0=x0, y0=y0)
    assert not sym
    assert angles[0] == pytest.approx(0.0, abs=1.0) and angles[1] == pytest.approx(40.0, abs=1.0)
    assert half == pytest.approx(20.0, abs=1.0)


def test_angles_relative_to_tilted_parent_and_offset_coordinates():
    phi, x0, y0 = y_field(24.0, -24.0, parent_angle=6.0, y_split=-3.0, x0=1000.0, xs=1030.0, length=35.0)
    info = split_info(phi, H, x0, y0, window=(5.0, 25.0))
    assert info.split and info.n_branches == 2
    assert info.half_angle == pytest.approx(24.0, abs=1.0)
    assert info.symmetric
    # the fitted lines meet at the geometric junction
    assert info.vertex_x == pytest.approx(1030.0, abs=0.5) and info.vertex_y == pytest.approx(-3.0, abs=0.5)
    # the detected split point lies a little ahead of the junction, where the bands separate
    assert 1030.0 <= info.split_x <= 1036.0


@pytest.mark.parametrize("theta", [15.0, 35.0])
def test_branch_tips_subgrid(theta):
    phi, x0, y0 = y_field(theta, -theta)
    br = find_branches(phi, H, x0, y0)
    assert len(br) == 2
    t = np.radians(theta)
    lo, hi = br
    # the most advanced point of the round cap around each segment end is atanh(½) ahead of the end
    end_x, end_y = 30.0 + 40.0 * np.cos(t), 40.0 * np.sin(t)
    assert hi.x == pytest.approx(end_x + np.arctanh(0.5), abs=0.02)
    assert hi.y == pytest.approx(end_y, abs=0.02)
    assert lo.x == pytest.approx(hi.x, abs=1e-9)
    assert lo.y == pytest.approx(-end_y, abs=0.02)
    assert lo.generation == hi.generation == 1
    assert np.isfinite(hi.split_x)


def test_straight_crack_one_branch_matches_tip_tracker():
    phi, x0, y0 = y_field(None, None, xs=47.3)
    br = find_branches(phi, H, x0, y0)
    assert len(br) == 1
    assert br[0].generation == 0 and np.isnan(br[0].split_x)
    tip = locate_tip(phi, H, x0, y0)
    assert br[0].x == pytest.approx(tip.x, abs=1e-9) and br[0].y == pytest.approx(tip.y, abs=1e-9)
    assert not split_info(phi, H, x0, y0).split
    half, sym, angles = branch_half_angle(phi, H, (5.0, 30.0), x0=x0, y0=y0)
    assert np.isnan(half) and not sym and angles == ()


def test_notched_blunt_tip_is_not_a_split():
    # a blunt tip with a small notch: two lobes shorter than min_length are pruned
    phi, x0, y0 = y_field(None, None, xs=40.0, w=1.0)
    ny, nx = phi.shape
    X = x0 + np.arange(nx)[None, :] * H
    Y = y0 + np.arange(ny)[:, None] * H
    # two lobes 0.7 ξ long ahead of the cap, separated by an intact notch on the axis
    phi = np.where((X > 40.3) & (X < 41.0) & (np.abs(Y) > 0.2) & (np.abs(Y) < 0.7), 0.2, phi)
    phi = np.where((X > 40.4) & (np.abs(Y) < 0.2), np.maximum(phi, 0.8), phi)
    br = find_branches(phi, H, x0, y0)
    assert len(br) == 1
    assert br[0].x > 40.9  # the tip is the most advanced lobe's
    # without pruning the notch shows up as two branches
    assert len(find_branches(phi, H, x0, y0, min_length=0.0)) == 2


def test_double_split_counts_three_tips():
    phi, x0, y0 = y_field(25.0, -25.0, length=20.0)
    # the upper branch splits again at its end
    ny, nx = phi.shape
    X = x0 + np.arange(nx)[None, :] * H
    Y = y0 + np.arange(ny)[:, None] * H
    ex, ey = 30.0 + 20 * np.cos(np.radians(25)), 20 * np.sin(np.radians(25))
    d = np.full(phi.shape, np.inf)
    for th in (50.0, 0.0):
        t = np.radians(th)
        d = np.minimum(d, _seg_dist(X, Y, ex, ey, ex + 20 * np.cos(t), ey + 20 * np.sin(t)))
    phi = np.minimum(phi, np.tanh(d))
    info = split_info(phi, H, x0, y0, window=(5.0, 18.0))
    assert info.n_branches == 3
    assert sorted(b.generation for b in info.branches) == [1, 2, 2]
    assert info.half_angle == pytest.approx(25.0, abs=1.0)


def test_intact_field_has_no_branches():
    assert find_branches(np.ones((50, 60)), H) == []
