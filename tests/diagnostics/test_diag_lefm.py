"""The analytic LEFM oracles used by the J-integral and ε_yy tests are themselves right."""
import numpy as np
import pytest

from dynfrac.diagnostics import lefm
from dynfrac.kernels.pointwise import stress_on
from dynfrac.kernels.operators import divergence, element_F
from dynfrac.model import ENERGIES

H = 0.1


def _grid(n=161):
    x = (np.arange(n) - (n - 1) / 2) * H + 0.05  # no node at the tip or on y = 0
    X, Y = np.meshgrid(x, x)
    return X, Y


def _div_P(ux, uy):
    F = element_F(ux, uy, H)
    return divergence(*stress_on(ENERGIES["linear"], F, 0.2), H)


def test_rayleigh_and_sign_change_speeds():
    assert lefm.rayleigh_speed(2.0) == pytest.approx(0.9325, abs=1e-4)  # SPEC: c_R = 0.9325 c_s
    assert lefm.eps_yy_sign_change_speed(2.0) == pytest.approx(0.732, abs=1e-3)
    assert lefm.poisson_ratio(2.0) == pytest.approx(1.0 / 3.0)


def test_static_field_in_equilibrium_and_traction_free():
    X, Y = _grid()
    ux, uy = lefm.williams_mode_i(X, Y, 1.0)
    dx, dy = _div_P(ux, uy)
    r = np.hypot(X, Y)[1:-1, 1:-1]
    far = (r > 2.0) & (np.abs(Y[1:-1, 1:-1]) > 0.5)
    # |∇·σ| vs the size of its terms, |σ|/r ~ r^{-3/2}
    assert np.max(np.abs(dx[far]) * r[far] ** 1.5) < 2e-3
    assert np.max(np.abs(dy[far]) * r[far] ** 1.5) < 2e-3


@pytest.mark.parametrize("v", [0.4, 0.87])
def test_steady_field_solves_the_moving_frame_wave_equation(v):
    X, Y = _grid()
    ux, uy, vx, vy = lefm.steady_mode_i(X, Y, 1.0, v)
    dx, dy = _div_P(ux, uy)
    # ρ ∂_tt u = v² ∂_xx u = −v ∂_x(∂_t u)
    acc_x = -v * (vx[1:-1, 2:] - vx[1:-1, :-2]) / (2 * H)
    acc_y = -v * (vy[1:-1, 2:] - vy[1:-1, :-2]) / (2 * H)
    r = np.hypot(X, Y)[1:-1, 1:-1]
    far = (r > 4.0) & (np.abs(Y[1:-1, 1:-1]) > 0.5)  # the stencils' error falls as (Δ/r)²
    res = np.hypot(dx - acc_x, dy - acc_y)[far]
    size = np.hypot(acc_x, acc_y)[far]
    assert np.linalg.norm(res) / np.linalg.norm(size) < 0.015
    # and the inertia is not negligible (a static field would fail this equation)
    assert np.median(np.abs(acc_y[far]) / (np.abs(dy[far]) + 1e-300)) > 0.5


@pytest.mark.parametrize("v", [0.3, 0.8])
def test_steady_field_K_and_traction_free_faces(v):
    K = 0.7
    x = np.array([0.5, 1.0, 4.0])
    eps = 1e-7
    # σ_yy ahead = K/√(2πx), from the analytic gradient
    def sig(xx, yy):
        h = 1e-6
        ux1, uy1, _, _ = lefm.steady_mode_i(xx + h, yy, K, v)
        ux0, uy0, _, _ = lefm.steady_mode_i(xx - h, yy, K, v)
        ux2, uy2, _, _ = lefm.steady_mode_i(xx, yy + h, K, v)
        ux3, uy3, _, _ = lefm.steady_mode_i(xx, yy - h, K, v)
        Fxx, Fyx = 1 + (ux1 - ux0) / (2 * h), (uy1 - uy0) / (2 * h)
        Fxy, Fyy = (ux2 - ux3) / (2 * h), 1 + (uy2 - uy3) / (2 * h)
        return ENERGIES["linear"].stress.py_func(Fxx, Fxy, Fyx, Fyy, 0.2)
    Pyy = np.array([sig(xi, 0.0)[3] for xi in x])
    assert np.allclose(Pyy, K / np.sqrt(2 * np.pi * x), rtol=1e-5)
    # on the upper face (y = +0) σ_yy = σ_xy = 0
    for xi in -x:
        P = sig(xi, 2e-6 + eps)
        assert abs(P[3]) < 1e-3 * K and abs(P[1]) < 1e-3 * K


def test_dynamic_G_tends_to_static():
    assert lefm.energy_release_rate(1.0, 1e-3) == pytest.approx(lefm.energy_release_rate(1.0), rel=1e-5)
    assert lefm.energy_release_rate(1.0) == pytest.approx(1.0 / 3.0)
    assert lefm.energy_release_rate(1.0, 0.9) > 3 * lefm.energy_release_rate(1.0)  # diverges at c_R
