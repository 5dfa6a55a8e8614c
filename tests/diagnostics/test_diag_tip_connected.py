"""The tip is the front of the crack's own φ < ½ region; other damage is an event, jumps are refused."""
import logging

import numpy as np
import pytest

from dynfrac.diagnostics.tip import (
    JUMP_MARGIN,
    crack_fronts,
    crack_mask,
    damage_spots,
    format_event,
    locate_tip,
    track_tip,
)
from dynfrac.setups.strip import crack_profile

H = 0.2  # Δ (ξ)


def strip_grid(height=40.0, width=100.0):
    ny, nx = int(round(height / H)) + 1, int(round(width / H)) + 1
    x = np.arange(nx) * H
    y = (np.arange(ny) - (ny - 1) // 2) * H
    X, Y = np.meshgrid(x, y)
    return X, Y, float(y[0])


def edge_crack(X, Y, x_end, width=1.0):
    """Edge crack on y = 0 whose φ = ½ contour ends at x = x_end (φ = ½ at distance ``width`` from its line)."""
    d = np.hypot(np.maximum(X - (x_end - width), 0.0), Y)
    return crack_profile(d, width)


def spot(X, Y, xc, yc, radius=1.0):
    return crack_profile(np.hypot(X - xc, Y - yc), radius)


def test_isolated_damaged_spot_is_not_the_tip():
    # the case: an edge crack to x = 40ξ and an isolated damaged spot at x = 70ξ (old answer: 71ξ)
    X, Y, y0 = strip_grid()
    phi = np.minimum(edge_crack(X, Y, 40.0), spot(X, Y, 70.0, 0.0))
    assert locate_tip(phi, H, 0.0, y0, anchor="all").x == pytest.approx(71.0, abs=0.1)  # any φ < ½ spot
    for anchor in ("auto", "left"):
        tip = locate_tip(phi, H, 0.0, y0, anchor=anchor)
        assert tip.found and tip.x == pytest.approx(40.0, abs=0.05) and tip.y == pytest.approx(0.0, abs=1e-9)
    events = []
    tip, new = track_tip(phi, H, 0.0, y0, 3.5, None, events)
    assert tip.x == pytest.approx(40.0, abs=0.05)
    assert [e["kind"] for e in new] == ["island"] and events == new
    ev = new[0]
    assert ev["t"] == 3.5 and ev["x"] == pytest.approx(70.0, abs=0.6) and ev["y"] == pytest.approx(0.0, abs=0.6)
    assert ev["x_lo"] > 68.0 and ev["x_hi"] < 72.0 and ev["phi_min"] < 0.5
    assert "x = 70" in format_event(ev) or "x = 69" in format_event(ev)
    # the same spot is reported once, not at every tick
    tip2, new2 = track_tip(phi, H, 0.0, y0, 3.6, {"t": 3.5, "x": tip.x, "y": tip.y}, events)
    assert new2 == [] and len(events) == 1 and tip2.x == pytest.approx(tip.x)


def test_treadmill_frame_offsets_positions():
    X, Y, y0 = strip_grid()
    phi = np.minimum(edge_crack(X, Y, 40.0), spot(X, Y, 70.0, 5.0))
    tip, new = track_tip(phi, H, 123.4, y0, 0.0)
    assert tip.x == pytest.approx(163.4, abs=0.05)
    assert new[0]["x"] == pytest.approx(193.4, abs=0.6) and new[0]["y"] == pytest.approx(5.0, abs=0.6)


def test_damage_below_0p9_away_from_the_crack_is_an_event_but_the_process_zone_is_not():
    X, Y, y0 = strip_grid()
    phi = edge_crack(X, Y, 40.0)
    assert (phi < 0.9).sum() > (phi < 0.5).sum()  # the crack's own φ < 0.9 halo
    assert damage_spots(phi, crack_mask(phi), H, 0.0, y0) == []
    weak = 1.0 - 0.3 * np.exp(-((X - 80.0) ** 2 + (Y - 10.0) ** 2) / 4.0)  # φ_min = 0.7, never broken
    phi2 = np.minimum(phi, weak)
    tip, new = track_tip(phi2, H, 0.0, y0, 1.0)
    assert tip.x == pytest.approx(40.0, abs=0.05)
    assert [e["kind"] for e in new] == ["damage"]
    assert new[0]["phi_min"] == pytest.approx(0.7, abs=1e-3)
    assert new[0]["x"] == pytest.approx(80.0, abs=1e-6) and new[0]["y"] == pytest.approx(10.0, abs=1e-6)


def test_split_crack_every_branch_front_and_the_leading_one_is_the_tip():
    X, Y, y0 = strip_grid()
    phi = edge_crack(X, Y, 40.0)
    # two branches from (40, 0) at ±20°, the upper one longer; plus an island further ahead
    for ang, length in ((20.0, 15.0), (-20.0, 10.0)):
        a = np.radians(ang)
        s = np.clip((X - 40.0) * np.cos(a) + Y * np.sin(a), 0.0, length)
        d = np.hypot(X - (40.0 + s * np.cos(a)), Y - s * np.sin(a))
        phi = np.minimum(phi, crack_profile(d, 1.0))
    phi = np.minimum(phi, spot(X, Y, 80.0, 0.0))
    tip = locate_tip(phi, H, 0.0, y0)
    up = (40.0 + 15.0 * np.cos(np.radians(20.0)), 15.0 * np.sin(np.radians(20.0)))
    assert tip.x == pytest.approx(up[0] + np.cos(np.radians(20.0)), abs=0.5)
    assert tip.y == pytest.approx(up[1], abs=1.0)
    fronts = crack_fronts(phi, H, 0.0, y0)
    assert len(fronts) == 2  # the island is not a branch
    assert fronts[0].x == pytest.approx(tip.x, abs=0.3) and fronts[0].y > 0 > fronts[1].y
    assert fronts[1].x < fronts[0].x - 2.0


def test_jump_guard_refuses_a_front_faster_than_the_fastest_wave():
    X, Y, y0 = strip_grid()
    phi = edge_crack(X, Y, 40.0)
    # a thin damaged bridge joins the crack to a far region: connected, but 20ξ ahead in 1 ξ/c_s
    bridge = np.where((X >= 40.0) & (X <= 60.0) & (np.abs(Y - 3.0) <= 0.25), 0.2, 1.0)
    phi = np.minimum(phi, np.minimum(bridge, np.where((X >= 38.0) & (X <= 41.0) & (Y >= 0) & (Y <= 3.2), 0.2, 1.0)))
    assert locate_tip(phi, H, 0.0, y0).x > 59.0  # connected: the plain front is the bridge's end
    prev = {"t": 2.0, "x": 40.0, "y": 0.0}
    events = []
    tip, new = track_tip(phi, H, 0.0, y0, 3.0, prev, events, c_max=2.0)
    allowed = 40.0 + 2.0 * 1.0 + JUMP_MARGIN
    assert [e["kind"] for e in new] == ["tip_jump"]
    assert new[0]["x_allowed"] == pytest.approx(allowed) and new[0]["x"] > 59.0
    assert tip.found and allowed - 1.0 < tip.x <= allowed + 3 * H  # the cut column's crossing, sub-grid
    assert "not followed" in format_event(new[0])
    # the next observation that still jumps extends the same event
    tip2, new2 = track_tip(phi, H, 0.0, y0, 4.0, {"t": 3.0, "x": tip.x, "y": tip.y}, events, c_max=2.0)
    assert new2 == [] and len(events) == 1 and events[0]["count"] == 2 and events[0]["t_last"] == 4.0
    # a front within the allowed advance is followed
    tip3, new3 = track_tip(phi, H, 0.0, y0, 20.0, {"t": 4.0, "x": tip2.x, "y": tip2.y}, events, c_max=2.0)
    assert new3 == [] and tip3.x > 59.0


def _setup(kind):
    """A real setup of the given kind on a 40ξ × 101ξ grid of spacing H."""
    from dynfrac.io import config_from_dict
    from dynfrac.setups import build_setup

    return build_setup(config_from_dict({"grid": {"height": 40.0, "width": 101.0, "spacing": H},
                                         "setup": {"kind": kind}}))


def test_centred_seed_anchor_is_its_centre():
    centred = _setup("centered")
    ny, nx = centred.grid.ny, centred.grid.nx
    X, Y, y0 = strip_grid(40.0, (nx - 1) * H)  # the setup's own nodes
    assert X.shape == (ny, nx) and y0 == pytest.approx(centred.y0)
    xc = centred.x_centre
    d = np.hypot(np.maximum(np.abs(X - xc) - 10.0, 0.0), Y)
    phi = np.minimum(crack_profile(d, 1.0), spot(X, Y, 85.0, 2.0))
    anchor = centred.crack_anchor
    assert anchor == ((ny - 1) // 2, (nx - 1) // 2)
    assert locate_tip(phi, H, 0.0, y0, anchor=anchor).x == pytest.approx(xc + 11.0, abs=0.05)
    assert locate_tip(phi, H, 0.0, y0).x == pytest.approx(xc + 11.0, abs=0.05)  # auto: the largest component
    assert _setup("strip").crack_anchor == "left"
    # a damaged region larger than the seed: the anchor still picks the seed, "largest" would not
    big = np.minimum(phi, np.where((np.abs(X - 85.0) < 6.0) & (np.abs(Y + 8.0) < 4.0), 0.1, 1.0))
    assert locate_tip(big, H, 0.0, y0, anchor=anchor).x == pytest.approx(xc + 11.0, abs=0.05)
    assert locate_tip(big, H, 0.0, y0, anchor="auto").x > 90.0


def test_no_crack_connected_gives_no_tip():
    X, Y, y0 = strip_grid()
    phi = spot(X, Y, 70.0, 0.0)
    assert not locate_tip(phi, H, 0.0, y0, anchor="left").found
    assert locate_tip(phi, H, 0.0, y0, anchor="auto").found  # auto falls back to the largest component


def test_treadmill_shift_is_bounded_by_the_fastest_wave():
    from dynfrac.kernels.common import State
    from dynfrac.model import ModelParameters
    from dynfrac.setups.strip import TREADMILL_MARGIN, StripSetup

    st = StripSetup(ModelParameters(energy="linear"), 10.0, 40.0, 0.2, delta_y=0.1)
    s = State.zeros(st.grid, np.float64)
    s.extra.update({"x0": 0.0, "treadmill_t": 1.0})
    x_tip = st.centre_col * 0.2 + 30.0  # 30ξ ahead of the centre: impossible in 1 ξ/c_s
    k = st.treadmill_shift(s, x_tip, t=2.0)
    assert k == int(np.floor((2.0 * 1.0 + TREADMILL_MARGIN) / 0.2 + 1e-9))
    assert s.extra["treadmill_capped"] == 1 and s.extra["treadmill_t"] == 2.0
    assert s.extra["x0"] == pytest.approx(k * 0.2)
    # an honest advance is followed exactly
    s2 = State.zeros(st.grid, np.float64)
    s2.extra.update({"x0": 0.0, "treadmill_t": 1.0})
    assert st.treadmill_shift(s2, st.centre_col * 0.2 + 1.05, t=2.0) == 5 and "treadmill_capped" not in s2.extra
    # without a time: only the nx − 2 cap (the old rule)
    s3 = State.zeros(st.grid, np.float64)
    s3.extra["x0"] = 0.0
    assert st.treadmill_shift(s3, x_tip) == 150


@pytest.mark.parametrize("degradation,height,warns", [("modified", 10.0, True), ("kkl", 10.0, False),
                                                      ("modified", 20.0, True), ("modified", 25.0, False),
                                                      ("modified", 200.0, False)])
def test_config_warns_when_the_far_field_damages_intact_material(caplog, degradation, height, warns):
    from dynfrac.io import load_config
    from dynfrac.model import uniaxial_energy_density

    with caplog.at_level(logging.WARNING, logger="dynfrac.config"):
        cfg = load_config(None, [f'model.degradation="{degradation}"', f"grid.height={height}",
                                 f"grid.width={2 * height}", "loading.w_over_gamma0=2.0"])
    p = cfg.model_params()
    e = uniaxial_energy_density(p.energy, cfg.far_field_strain(), p.j_min)
    lines = [r.getMessage() for r in caplog.records if r.name == "dynfrac.config"]
    assert bool(lines) == warns
    if degradation == "modified":
        assert (e > p.e_c / 4) == warns  # the threshold itself: g'(1) = 4, w'(1) = -1
    if warns:
        assert "e_c" in lines[0] and f"{p.e_c / 4:.4g}" in lines[0]
