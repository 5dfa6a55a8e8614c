"""The treadmill strip: relaxation, symmetry, treadmill shift."""
import numpy as np
import pytest

from dynfrac.diagnostics.tip import locate_tip
from dynfrac.kernels import make_stepper
from dynfrac.kernels.operators import divergence, element_F, corner_mean
from dynfrac.kernels.pointwise import stress_on
from dynfrac.model import DEGRADATIONS, ENERGIES, ModelParameters
from dynfrac.setups.strip import StripSetup


def small_strip(energy="neo-hookean", noise=0.0, **kw):
    p = ModelParameters(energy=energy)
    return StripSetup(p, kw.pop("height", 10.0), kw.pop("width", 20.0), 0.2, w_over_gamma0=2.0, noise=noise, **kw)


@pytest.fixture(scope="module")
def relaxed():
    st = small_strip()
    s, rep = st.initial_state()
    return st, s, rep


def test_relaxation_reaches_its_residual_and_far_field_is_uniform():
    st = small_strip(width=40.0)
    s, rep = st.initial_state()
    assert rep.converged and rep.residual <= st.relax_tol
    assert rep.history[0] > 1e-3  # it had work to do
    # independent check of the residual: ∇·P at interior nodes
    g = DEGRADATIONS["kkl"].fn.py_func(s.phi)[0]
    P = stress_on(ENERGIES["neo-hookean"], element_F(s.ux, s.uy, 0.2), 0.2)
    fx, fy = divergence(*(corner_mean(g) * p for p in P), 0.2)
    assert max(np.abs(fx).max(), np.abs(fy).max()) * 0.2 / st.params_stress_scale() <= 1.01 * rep.residual
    # far ahead of the tip: uniform uniaxial strain 2δ_y/H, u_x ≈ 0
    far = st.grid.nx - 1
    eyy = np.diff(s.uy[:, far]) / 0.2
    assert np.allclose(eyy, st.strain, rtol=2e-3)
    # u_x is not exactly 0 there: the opening crack draws the strip in by ~1 % of δ_y at H = 10ξ
    assert np.abs(s.ux[:, far]).max() < 3e-2 * st.delta_y
    # grips hold u_y = ±δ_y, u_x = 0
    assert np.allclose(s.uy[-1], st.delta_y) and np.allclose(s.uy[0], -st.delta_y)
    assert np.all(s.ux[[0, -1]] == 0.0)


def test_symmetric_straight_crack_keeps_y_tip_zero(relaxed):
    st, s0, _ = relaxed
    s = s0.copy()
    stepper = make_stepper("cpu", st.params, st.grid, 8e-4, st.boundaries, st.damping_profile(0.0, 10.0))
    x_start = locate_tip(s.phi, 0.2, 0.0, st.y0).x
    for _ in range(6):
        stepper.step(s, 500)
        tip = locate_tip(s.phi, 0.2, 0.0, st.y0)
        assert abs(tip.y) < 1e-9, tip
    assert tip.x > x_start + 0.5  # the crack ran
    # the fields stay mirror-symmetric about y = 0 to round-off
    assert np.abs(s.phi - s.phi[::-1]).max() < 1e-9
    assert np.abs(s.uy + s.uy[::-1]).max() < 1e-9 * np.abs(s.uy).max()
    assert np.abs(s.ux - s.ux[::-1]).max() < 1e-9 * max(np.abs(s.ux).max(), 1e-12)


def test_treadmill_shift_is_exact(relaxed):
    st, s0, _ = relaxed
    s = s0.copy()
    rng = np.random.default_rng(1)
    for k in ("vx", "vy", "ax", "ay"):
        getattr(s, k)[1:-1, 1:-1] = rng.normal(size=(st.grid.ny - 2, st.grid.nx - 2))
    before = {k: v.copy() for k, v in s.arrays().items()}
    k_expected = 7
    x_tip = (st.centre_col + k_expected + 0.4) * 0.2
    k = st.treadmill_shift(s, x_tip)
    assert k == k_expected
    assert s.extra["x0"] == pytest.approx(k * 0.2)
    ff = st.far_field(s)
    for name, arr in s.arrays().items():
        assert np.array_equal(arr[:, :-k], before[name][:, k:]), name
        for c in range(1, k + 1):
            assert np.array_equal(arr[:, -c], ff[name]), name
    # the appended column is the intact, strained, resting right column of the relaxed state
    assert np.all(s.phi[:, -1] == 1.0) and np.all(s.vx[:, -1] == 0.0) and np.all(s.ay[:, -1] == 0.0)
    assert np.array_equal(s.uy[:, -1], s0.uy[:, -1]) and np.array_equal(s.ux[:, -1], s0.ux[:, -1])
    assert s.uy[-1, -1] == pytest.approx(st.delta_y) and s.uy[0, -1] == pytest.approx(-st.delta_y)
    # ... which is the uniform uniaxial strain to within the box's decay (1e-2 of δ_y here)
    assert np.abs(s.uy[:, -1] - st.strain * st.y).max() < 1e-2 * st.delta_y
    # no shift while the tip is behind the centre
    assert st.treadmill_shift(s, s.extra["x0"] + (st.centre_col - 1) * 0.2) == 0


def test_load_from_w_over_gamma0_uses_the_energy_density():
    for energy in ("neo-hookean", "linear"):
        st = small_strip(energy)
        e = ENERGIES[energy].energy.py_func(1.0, 0.0, 0.0, 1.0 + st.strain, 0.2)
        assert st.height * e / st.params.Gamma0 == pytest.approx(2.0, rel=1e-10)
