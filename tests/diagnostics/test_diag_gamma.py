"""Γ(v) series helpers."""
import numpy as np
import pytest

from dynfrac.diagnostics.gamma import bin_by_speed, gamma_from_J, tip_speed


def test_tip_speed_exact_for_quadratic_motion():
    t = np.linspace(0, 50, 501)
    x = 3.0 + 0.2 * t + 0.01 * t * t
    v = tip_speed(t, x, window=4.0)
    inner = (t > 2.5) & (t < 47.5)
    assert np.allclose(v[inner], 0.2 + 0.02 * t[inner], rtol=1e-10)
    assert np.isnan(tip_speed(t[:2], x[:2], 1.0)).all()


def test_gamma_from_J_and_binning():
    v = np.array([0.01, 0.2, 0.4, 0.6, 0.61, 0.8])
    J = 0.3 * v * (1 + v)  # Γ = 0.3(1 + v)
    g = gamma_from_J(J, v, min_speed=0.05)
    assert np.isnan(g[0])
    assert np.allclose(g[1:], 0.3 * (1 + v[1:]))
    # a left-moving tip: Γ uses |v|
    assert gamma_from_J([0.12], [-0.4])[0] == pytest.approx(0.3)
    vc, gm, gs, n = bin_by_speed(v, g, [0.0, 0.5, 0.7, 1.0])
    assert list(n) == [2, 2, 1]  # the nan sample is dropped
    assert gm[1] == pytest.approx(0.3 * (1 + 0.605)) and vc[1] == pytest.approx(0.605)
    vc, gm, gs, n = bin_by_speed(v, g, [0.0, 0.1, 0.15])
    assert n[1] == 0 and np.isnan(gm[1]) and vc[1] == pytest.approx(0.125)
