"""Diagnostics on a real phase-field crack: the relaxed mode-I strip (dynfrac.setups.strip).

For a semi-infinite crack in a long strip under fixed grips, the energy release rate is exactly the
stored energy per unit area far ahead, 𝒲 = H e(2δ_y/H): the static J-integral around the relaxed
phase-field tip (contour crossing the broken wake) must give 𝒲 for every box.
"""
import numpy as np
import pytest

from dynfrac.diagnostics.fields import eps_yy_ahead, nonlinear_length
from dynfrac.diagnostics.jintegral import j_integral, static_j_integral
from dynfrac.diagnostics.tip import locate_tip
from dynfrac.model import ModelParameters
from dynfrac.setups.strip import StripSetup

H = 0.2


def _relaxed(energy, load):
    p = ModelParameters(energy=energy, e_c=0.1)
    setup = StripSetup(p, height=20.0, width=40.0, spacing=H, w_over_gamma0=load, noise=0.0)
    s, rep = setup.initial_state()
    assert rep.converged
    return p, setup, s


@pytest.fixture(scope="module")
def strips():
    return {key: _relaxed(*key) for key in [("linear", 1.0), ("neo-hookean", 1.0), ("neo-hookean", 3.0)]}


@pytest.mark.parametrize("key", [("linear", 1.0), ("neo-hookean", 1.0), ("neo-hookean", 3.0)])
def test_static_j_equals_strip_energy_release_rate(strips, key):
    p, setup, s = strips[key]
    tip = locate_tip(s.phi, H, 0.0, setup.y0)
    Js = [static_j_integral(s.ux, s.uy, s.phi, p, H, (tip.x, tip.y), b, 0.0, setup.y0) for b in (4.0, 8.0, 16.0)]
    assert np.allclose(Js, setup.W, rtol=0.005)
    # at rest the dynamic 𝒥 vanishes identically (no flux), whatever speed is assumed for the contour
    assert j_integral(s, p, H, (tip.x, tip.y), 8.0, 0.0, 0.0, setup.y0) == 0.0


def test_nonlinear_length_on_relaxed_strips(strips):
    ells = {}
    for key, (p, setup, s) in strips.items():
        ells[key] = nonlinear_length(s.ux, s.uy, s.phi, p, H)
    assert ells[("linear", 1.0)] == 0.0
    assert ells[("neo-hookean", 1.0)] > 0.5
    assert ells[("neo-hookean", 3.0)] > ells[("neo-hookean", 1.0)]


def test_eps_yy_far_ahead_is_the_grip_strain(strips):
    p, setup, s = strips[("linear", 1.0)]
    tip = locate_tip(s.phi, H, 0.0, setup.y0)
    d, e = eps_yy_ahead(s.ux, s.uy, H, tip.x, 0.0, y0=setup.y0)
    # a static crack: ε_yy > 0 ahead, concentrated at the tip, relaxing to the uniform grip strain
    assert np.all(e[d > 0.5] > 0)
    assert e[(d > 0.5)][0] > 1.5 * setup.strain
    far = d > 15.0
    assert np.allclose(e[far], setup.strain, rtol=0.02)
