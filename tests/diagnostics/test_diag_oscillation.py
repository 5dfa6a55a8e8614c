"""Oscillation detection on synthetic crack paths: λ and A recovered, straight paths rejected."""
import numpy as np
import pytest

from dynfrac.diagnostics.oscillation import analyze_path, estimate_noise, onset_velocity


def _nonuniform_x(rng, x_end, n):
    # tip samples at a varying speed: dense where the tip is slow, plus random jitter
    s = np.sort(rng.uniform(0.0, 1.0, n))
    return x_end * (0.3 * s + 0.7 * s * s)


@pytest.mark.parametrize("lam,amp", [(13.0, 0.3), (8.0, 1.0), (25.0, 0.15), (13.0, 2.5), (40.0, 0.5)])
def test_sinusoid_wavelength_and_amplitude_recovered(lam, amp):
    rng = np.random.default_rng(int(lam * 10 + amp * 100))
    x = _nonuniform_x(rng, 12 * lam, 4000)
    # offset, slow drift, random phase, noise ~1e-3 ξ
    y = 0.4 + 0.002 * x + amp * np.sin(2 * np.pi * x / lam + rng.uniform(0, 2 * np.pi))
    y += 1e-3 * rng.standard_normal(x.size)
    r = analyze_path(x, y)
    assert r.oscillating
    assert r.wavelength == pytest.approx(lam, rel=0.02)
    assert r.amplitude == pytest.approx(amp, rel=0.02)
    assert r.wavelength_fft == pytest.approx(lam, rel=0.05)
    assert r.n_cycles >= 9
    assert r.onset_x < 1.5 * lam


def test_unsorted_duplicate_samples_are_accepted():
    rng = np.random.default_rng(3)
    x = np.linspace(0, 130, 2000)
    y = 0.7 * np.sin(2 * np.pi * x / 13.0)
    k = rng.permutation(x.size)
    xx = np.concatenate([x[k], x[:50]])  # shuffled, with repeated samples
    yy = np.concatenate([y[k], y[:50]])
    r = analyze_path(xx, yy)
    assert r.oscillating
    assert r.wavelength == pytest.approx(13.0, rel=0.01)
    assert r.amplitude == pytest.approx(0.7, rel=0.01)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_straight_noisy_path_not_oscillating(seed):
    rng = np.random.default_rng(seed)
    x = _nonuniform_x(rng, 300.0, 5000)
    y = 0.01 + 1e-3 * rng.standard_normal(x.size)
    r = analyze_path(x, y)
    assert not r.oscillating
    assert np.isnan(r.wavelength) and np.isnan(r.amplitude) and np.isnan(r.onset_x)
    assert r.noise == pytest.approx(1e-3, rel=0.2)


def test_lattice_steps_and_drift_not_oscillating():
    # a pinned crack jumping between grid rows now and then is not an oscillation
    x = np.linspace(0, 200, 4000)
    y = 0.2 * np.floor(x / 70.0) + 1e-3 * np.random.default_rng(5).standard_normal(x.size)
    assert not analyze_path(x, y).oscillating


def test_single_cycle_below_min_cycles():
    x = np.linspace(0, 100, 3000)
    y = np.where((x > 40) & (x < 53), 0.5 * np.sin(2 * np.pi * (x - 40) / 13.0), 0.0)
    assert not analyze_path(x, y, min_cycles=2).oscillating
    assert analyze_path(x, y, min_cycles=1).oscillating


def test_threshold_controls_detection():
    x = np.linspace(0, 130, 3000)
    y = 0.03 * np.sin(2 * np.pi * x / 13.0)
    assert not analyze_path(x, y).oscillating  # default threshold 0.05 ξ
    r = analyze_path(x, y, threshold=0.01)
    assert r.oscillating and r.amplitude == pytest.approx(0.03, rel=0.02)


def test_onset_of_growing_oscillation_and_restriction_to_steady_part():
    lam = 13.0
    x = np.linspace(0, 400, 20000)
    x_on = 150.0
    env = np.where(x < x_on, 0.0, 0.8 * (1 - np.exp(-(x - x_on) / 30.0)))
    y = env * np.sin(2 * np.pi * (x - x_on) / lam) + 1e-3 * np.random.default_rng(7).standard_normal(x.size)
    r = analyze_path(x, y)
    assert r.oscillating
    # the first cycle above the 0.05 ξ threshold starts within two wavelengths of the true onset
    assert x_on - 1e-6 <= r.onset_x <= x_on + 2 * lam
    assert r.wavelength == pytest.approx(lam, rel=0.02)
    # on the saturated part only, A is the saturated amplitude
    rs = analyze_path(x, y, x_min=300.0)
    assert rs.amplitude == pytest.approx(0.8 * (1 - np.exp(-(320 - x_on) / 30.0)), rel=0.03)
    assert rs.x_range[0] >= 300.0


def test_noise_estimate_nonuniform():
    rng = np.random.default_rng(11)
    x = np.sort(rng.uniform(0, 100, 5000))
    y = np.sin(x / 5.0) + 0.01 * rng.standard_normal(x.size)
    assert estimate_noise(x, y) == pytest.approx(0.01, rel=0.1)


def test_onset_velocity_interpolates_speed_at_onset():
    t = np.linspace(0, 100, 1001)
    v = 0.5 + 0.004 * t  # accelerating crack
    x = 0.5 * t + 0.002 * t * t
    x_on = 0.5 * 60 + 0.002 * 3600  # reached at t = 60
    assert onset_velocity(t, x, v, x_on) == pytest.approx(0.5 + 0.24, rel=1e-6)
    assert onset_velocity(t, x, v, x_on, window=4.0) == pytest.approx(0.74, rel=1e-3)
    assert np.isnan(onset_velocity(t, x, v, float("nan")))
    assert np.isnan(onset_velocity(t, x, v, 1e6))
