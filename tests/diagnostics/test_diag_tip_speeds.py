"""Speeds for analysis: the centred Savitzky–Golay derivative (no lag), the stick–slip residual, the
flag for sustained speeds above the prestretched far field's c_R and c_s, and v_c at the envelope onset."""
import numpy as np
import pytest

from dynfrac.diagnostics.tip import savgol_speed, smoothed_velocity, speed_report, stick_slip


def test_centred_speed_has_no_lag_on_an_accelerating_tip():
    t = np.arange(0.0, 60.0, 0.05)
    a = 0.01
    x = 10.0 + 0.5 * t + 0.5 * a * t * t
    v = savgol_speed(t, x, window=4.0)
    assert np.allclose(v, 0.5 + a * t, atol=1e-9)  # exact for a polynomial of degree ≤ 3, ends included
    # the run's trailing 1 ξ/c_s slope lags by half its window: a v biased low by a/2
    k = 800
    trailing = smoothed_velocity(t[: k + 1], x[: k + 1], 1.0)
    assert trailing == pytest.approx(0.5 + a * (t[k] - 0.5), abs=1e-9)
    assert v[k] - trailing == pytest.approx(0.5 * a, abs=1e-9)


def test_stick_slip_is_separated_from_the_smooth_speed():
    h, vbar, A = 0.2, 0.9, 0.03
    P = h / vbar  # one lattice node per period
    t = np.arange(0.0, 80.0, 0.01)
    x = 5.0 + vbar * t + A * np.sin(2 * np.pi * t / P)
    rep = speed_report(t, x, window=4.0, spacing=h, transient=2.0)
    assert rep["v_max"] == pytest.approx(vbar, abs=5e-3)  # not vbar + 2πA/P = 1.75
    ss = rep["stick_slip"]
    assert ss["period"] == pytest.approx(P, rel=0.01)
    assert ss["amplitude"] == pytest.approx(A, rel=0.03)
    assert ss["speed_amplitude"] == pytest.approx(2 * np.pi * A / P, rel=0.04)
    assert ss["lattice_period"] == pytest.approx(P, rel=1e-3)
    assert ss["nyquist_period"] == pytest.approx(0.02)
    # a smooth tip has (almost) none
    assert stick_slip(t, 5.0 + vbar * t)["amplitude"] < 1e-9


def test_sustained_speed_above_c_R_is_flagged_and_a_short_spike_is_not():
    t = np.arange(0.0, 60.0, 0.05)
    v_true = 0.8 + 0.17 * 0.5 * (1 + np.tanh((t - 20.0) / 2.0))  # a smooth acceleration to 0.97 c_s
    x = np.cumsum(v_true) * 0.05
    lim = {"c_R_prestretched": 0.9325, "c_s_prestretched": 1.0}
    rep = speed_report(t, x, window=2.0, limits=lim)
    above = rep["above"]["c_R_prestretched"]
    assert above["sustained"] and above["duration"] > 30.0 and above["v_peak"] == pytest.approx(0.97, abs=0.01)
    assert not rep["above"]["c_s_prestretched"]["sustained"]
    assert len(rep["warnings"]) == 1 and "c_R_prestretched" in rep["warnings"][0]
    # a bump above c_R shorter than the window is not sustained
    v2 = 0.9 + 0.06 * np.exp(-(((t - 30.0) / 0.6) ** 2))
    rep2 = speed_report(t, np.cumsum(v2) * 0.05, window=2.0, limits=lim)
    assert rep2["above"]["c_R_prestretched"]["duration"] < 2.0 and rep2["warnings"] == []


def test_path_measurements_v_c_is_the_speed_at_the_envelope_onset():
    from dynfrac.diagnostics.oscillation import path_measurements

    t = np.linspace(0.0, 700.0, 14001)
    x = 0.85 * t + 0.05 * t**2 / 700.0  # v = 0.85 + 0.1 t / 700
    t_on = 300.0
    x_on = 0.85 * t_on + 0.05 * t_on**2 / 700.0
    s = np.maximum(x - x_on, 0.0)
    A = 0.5 / np.sqrt(1.0 + (0.5**2 / 1e-4**2 - 1.0) * np.exp(-2 * 0.06 * s))
    y = A * np.sin(2 * np.pi * x / 13.0)
    ts = {"t": t, "x_tip": x, "y_tip": y, "v": np.full_like(t, np.nan)}  # no trailing v: the centred one is used
    pa, d = path_measurements(ts)
    assert d["onset_x_envelope"] == pytest.approx(x_on, abs=6.0)
    assert d["v_c"] == pytest.approx(0.85 + 0.1 * t_on / 700.0, abs=2e-3)
    assert d["growth_rate"] == pytest.approx(0.06, rel=0.05)


def test_analyze_run_writes_speeds_wave_speeds_and_the_warning(tmp_path):
    from dynfrac.analysis import analyze_run
    from dynfrac.io import RunDirectory, TimeseriesWriter, config_from_dict
    from dynfrac.model.waves import far_field_speeds
    from dynfrac.simulation import TIMESERIES_COLUMNS

    doc = {"grid": {"height": 10.0, "width": 20.0}, "loading": {"w_over_gamma0": 2.0},
           "time": {"dt": 8e-4, "phi_substeps": 1}, "run": {"progress": False},
           "output": {"figures": False}}
    cfg = config_from_dict(doc)
    rd = RunDirectory.create(tmp_path / "syn", cfg)
    t = np.arange(0.0, 40.0, 0.08)
    x = 10.0 + np.cumsum(0.745 + 0.245 * np.tanh((t - 5.0) / 1.5)) * 0.08
    with TimeseriesWriter(rd.timeseries, TIMESERIES_COLUMNS) as w:
        for k in range(t.size):
            row = {c: 0.0 for c in TIMESERIES_COLUMNS}
            row.update({"step": int(k * 100), "t": float(t[k]), "x_tip": float(x[k]), "v": 0.99})
            w.append(row)
    an = analyze_run(rd.path, figures=False)["analysis"]
    ref = far_field_speeds(cfg.model.energy, cfg.far_field_strain(), cfg.model.j_min)
    assert an["speeds"]["c_R_prestretched"] == pytest.approx(ref["c_R_prestretched"])
    assert an["speeds"]["c_R_prestretched"] > 0.9325  # neo-Hookean prestrain raises c_R …
    assert an["speeds"]["c_s_prestretched"] == pytest.approx(1.0)  # … but not c_s along x
    assert an["tip_series"]["v_max"] == pytest.approx(0.99, abs=0.01)
    assert any("c_R_prestretched" in w for w in an["warnings"])


def test_located_tip_on_an_oscillating_path_moves_at_the_paths_x_speed():
    """A crack whose tip runs at a fixed path speed V along y = A sin(2πx/λ) (A = 1ξ, λ = 20ξ: the saturated
    KKL oscillation of validation/oscillation) has the x-speed V cos θ, θ the path's slope angle: between
    0.954 V and V, never above. The tip located in its φ field (a tanh profile of the distance to the path)
    must give that x-speed (Savitzky–Golay, 4ξ/c_s) to 0.005 c_s — so a measured x-speed above V in a run is
    the front's, not the locator's."""
    from scipy.spatial import cKDTree

    from dynfrac.diagnostics.tip import locate_tip

    h, A, lam, V = 0.2, 1.0, 20.0, 0.95
    k = 2 * np.pi / lam
    X, Y = np.arange(0.0, 70.0 + 1e-9, h), np.arange(-8.0, 8.0 + 1e-9, h)
    xx, yy = np.meshgrid(X, Y)
    nodes = np.c_[xx.ravel(), yy.ravel()]
    xs = np.arange(0.0, 70.0, 0.01)
    ys = A * np.sin(k * xs)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(xs), np.diff(ys)))])
    s0 = np.interp(15.0, xs, s)
    ts = np.arange(0.0, 40.0, 0.25)
    x_loc, x_end = [], []
    for t in ts:
        n = int(np.searchsorted(s, s0 + V * t))
        d, _ = cKDTree(np.c_[xs[:n], ys[:n]]).query(nodes, distance_upper_bound=3.0)
        phi = np.tanh(np.maximum(np.minimum(d, 3.0) - 0.25, 0.0)).reshape(xx.shape)
        tip = locate_tip(phi, h, x0=0.0, y0=-8.0, anchor="left")
        x_loc.append(tip.x)
        x_end.append(xs[n - 1])
    x_end = np.array(x_end)
    v_exact = V * np.cos(np.arctan(A * k * np.cos(k * x_end)))
    v = savgol_speed(ts, np.array(x_loc), window=4.0)
    m = (ts > 4.0) & (ts < 36.0)  # away from the filter's ends
    assert np.ptp(v_exact[m]) > 0.04  # the path's own x-speed swing is resolved …
    assert np.max(np.abs(v - v_exact)[m]) < 0.005  # … and followed
    assert np.max(v[m]) < V + 0.002
