"""Threshold-free oscillation amplitude and onset: the envelope of the tip path, its noise floor, the
exponential growth of a Hopf-like path and the onset where it starts (dynfrac.diagnostics.oscillation)."""
import numpy as np
import pytest

from dynfrac.diagnostics.oscillation import BAND_WIDTH, analyze_path, onset_velocity, path_envelope

LAM = 13.0


def hopf_path(x, x_on=200.0, a0=1e-4, a_sat=0.5, g=0.08, lam=LAM, phase=0.3):
    """A(x) = a0 before x_on, then the Landau (supercritical Hopf) solution dA/dx = g A (1 − A²/a_sat²)."""
    s = np.maximum(x - x_on, 0.0)
    A = a_sat / np.sqrt(1.0 + (a_sat**2 / a0**2 - 1.0) * np.exp(-2.0 * g * s))
    return A, A * np.sin(2 * np.pi * x / lam + phase)


@pytest.mark.parametrize("g,x_on,noise", [(0.08, 200.0, 0.0), (0.05, 180.0, 1e-6), (0.12, 250.0, 1e-6)])
def test_hopf_growth_from_1e_4_gives_onset_and_growth_rate(g, x_on, noise):
    rng = np.random.default_rng(int(g * 1000))
    x = np.sort(rng.uniform(0.0, 600.0, 30000))
    A, y = hopf_path(x, x_on=x_on, g=g)
    y = y + 0.01 + 1e-4 * x / 600 + noise * rng.standard_normal(x.size)
    r = analyze_path(x, y)
    assert r.oscillating and r.wavelength == pytest.approx(LAM, rel=0.01)
    assert r.growth_rate == pytest.approx(g, rel=0.05)
    assert r.onset_x_envelope == pytest.approx(x_on, abs=1.5)  # the band-pass bias e^{g²σ_x²/2} is 2.7–4.1ξ
    assert r.base_amplitude == pytest.approx(1e-4, rel=0.1)
    assert r.amplitude_saturated == pytest.approx(0.5, rel=0.02)
    # A → 0 at onset is measurable: the envelope follows A(x) far below the old 0.05 ξ floor (on a growing
    # e^{gx} the Gaussian band-pass of width σ_x reads e^{g²σ_x²/2} high; exactly so, hence the fit's correction)
    sig_x = LAM / (2 * np.pi * BAND_WIDTH)
    for a_true in (1e-3, 3e-3, 1e-2):
        xa = x_on + np.log(a_true / 1e-4) / g
        assert r.amplitude_at(xa) == pytest.approx(a_true * np.exp(0.5 * (g * sig_x) ** 2), rel=0.1), a_true
    assert r.amplitude_at(x_on - 3 * sig_x) == pytest.approx(1e-4, rel=0.05)
    assert r.amplitude == pytest.approx(0.5, rel=0.02)  # A: the saturated envelope, not a mean over the growth


def test_onset_velocity_at_the_envelope_onset():
    t = np.linspace(0.0, 700.0, 7001)
    v = 0.85 + 0.1 * t / 700.0  # accelerating through v_c
    x = 0.85 * t + 0.05 * t**2 / 700.0
    x_on = 0.85 * 300 + 0.05 * 300**2 / 700.0  # reached at t = 300, v = 0.892857
    _, y = hopf_path(x, x_on=x_on, g=0.06)
    r = analyze_path(x, y)
    vc = onset_velocity(t, x, v, r.onset_x_envelope)
    assert vc == pytest.approx(0.85 + 0.1 * 300 / 700, abs=0.01)


def test_noise_floor_from_the_path_itself():
    rng = np.random.default_rng(4)
    x = np.sort(rng.uniform(0.0, 400.0, 20000))
    y = 2e-3 * rng.standard_normal(x.size)
    r = analyze_path(x, y)
    assert not r.oscillating
    assert np.isnan(r.growth_rate) and np.isnan(r.onset_x_envelope)
    assert r.noise == pytest.approx(2e-3, rel=0.1) and 0 < r.noise_floor < 2e-3
    # the envelope of band-passed white noise: its rms is the predicted floor
    dx = 0.02
    xs = np.arange(200000) * dx
    for lam in (8.0, 13.0):
        env = path_envelope(xs, 2e-3 * rng.standard_normal(xs.size), dx, lam, 2e-3)
        assert float(np.sqrt(np.mean(env["envelope"] ** 2))) == pytest.approx(env["noise_floor"], rel=0.1)


def test_saturated_sinusoid_has_no_growth_and_the_envelope_amplitude():
    x = np.linspace(0.0, 260.0, 8000)
    y = 0.2 * np.sin(2 * np.pi * x / LAM)
    r = analyze_path(x, y)
    assert r.amplitude == pytest.approx(0.2, rel=0.01) and r.amplitude_saturated == pytest.approx(0.2, rel=0.01)
    assert np.isnan(r.growth_rate) and np.isnan(r.onset_x_envelope)
