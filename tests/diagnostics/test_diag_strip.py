"""Diagnostics on a real phase-field crack: the relaxed mode-I strip (dynfrac.setups.strip).

For a semi-infinite crack in a long strip under fixed grips, the energy release rate is exactly the
stored energy per unit area far ahead, 𝒲 = H e(2δ_y/H): the static J-integral around the relaxed
phase-field tip (contour crossing the broken wake) must give 𝒲 for every box.
"""
import numpy as np
import pytest

from dynfrac.diagnostics.fields import eps_yy_ahead, nonlinear_length, nonlinearity_ratio
from dynfrac.diagnostics.jintegral import j_integral, snap_box, static_j_integral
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


@pytest.mark.parametrize("key", [("linear", 1.0), ("neo-hookean", 3.0)])
@pytest.mark.parametrize("v", [0.02, -0.02, 0.3])
def test_dynamic_j_of_the_translated_strip(strips, key, v):
    """The relaxed strip translated steadily, u(x − v t, y): at t = 0 the node velocity is −v ∂_x u.
    Then ∂_t u = −v ∂_x u exactly, so 𝒥(v) = v (J_static + ∮ T̃ n_x dC) with T̃ = ½ f |∂_x u|² v² —
    Rice's J (= 𝒲) plus a kinetic term O(v²). For |v| ≪ 1 the dynamic 𝒥/v must reproduce 𝒲 for either sign
    of v; at v = 0.3 the kinetic term is small on this field (< 2 %). (The old test used v ≡ 0, where 𝒥 is
    identically zero.) The kinetic term itself is checked in closed form by the plane-wave test below."""
    p, setup, s = strips[key]
    tip = locate_tip(s.phi, H, 0.0, setup.y0)
    dxux = np.gradient(s.ux, H, axis=1)
    dxuy = np.gradient(s.uy, H, axis=1)
    st = {"phi": s.phi, "ux": s.ux, "uy": s.uy, "vx": -v * dxux, "vy": -v * dxuy}
    for b in (8.0, 16.0):
        J = j_integral(st, p, H, (tip.x, tip.y), b, v, 0.0, setup.y0)
        assert J / v == pytest.approx(setup.W, rel=0.02 if abs(v) > 0.1 else 0.007), (b, J / v)


@pytest.mark.parametrize("c,direction", [(1.0, "x"), (2.0, "x"), (1.0, "y")])
@pytest.mark.parametrize("V", [(0.4, 0.0), (-0.7, 0.0), (0.3, 0.5)])
def test_dynamic_j_of_a_plane_wave_is_the_rate_of_box_energy(c, direction, V):
    """No singularity: 𝒥 over a box moving with velocity V is d/dt ∫_box (U + T) dA (energy conservation).
    A plane wave u(s − c t), s = x or y, of the linear energy (shear wave c = c_s = 1: u ⊥ s; dilatational
    c = c_d = 2: u ∥ s) has U + T = ε(s − ct) with ε = A²k²cos²(k(s − ct)) (shear) or 4A²k²cos² (P wave),
    and a box of side b moving with V gives, in closed form,
        𝒥 = b (V_s − c) [ε(s_hi) − ε(s_lo)],
    which is neither zero nor symmetric in V. (Discretisation: element-centre densities, O((kΔ)²).)"""
    p = ModelParameters(energy="linear", kinetic="one")
    n = 161
    x = np.arange(n) * H
    X, Y = np.meshgrid(x, x)
    A, k = 0.01, 2 * np.pi / 9.0
    S = X if direction == "x" else Y
    u = A * np.sin(k * S)
    du = -A * k * c * np.cos(k * S)  # ∂_t u at t = 0
    z = np.zeros_like(X)
    shear = c == 1.0
    if direction == "x":
        ux, uy, vx, vy = (z, u, z, du) if shear else (u, z, du, z)
    else:
        ux, uy, vx, vy = (u, z, du, z)  # shear wave travelling in y
    amp = (1.0 if shear else 4.0) * A * A * k * k
    st = {"phi": np.ones_like(X), "ux": ux, "uy": uy, "vx": vx, "vy": vy}
    centre = (15.03, 14.97)
    for b in (6.0, 10.0):
        bx = snap_box(X.shape, H, centre, b)
        lo = (bx.i_lo + 0.5) * H if direction == "x" else (bx.j_lo + 0.5) * H
        hi = (bx.i_hi + 0.5) * H if direction == "x" else (bx.j_hi + 0.5) * H
        side = bx.side_y if direction == "x" else bx.side_x
        Vs = V[0] if direction == "x" else V[1]
        eps = lambda s_: amp * np.cos(k * s_) ** 2  # noqa: E731
        expect = side * (Vs - c) * (eps(hi) - eps(lo))
        J = j_integral(st, p, H, centre, b, V)
        assert abs(expect) > 1e-5
        assert J == pytest.approx(expect, rel=0.02, abs=1e-3 * side * amp), (b, J, expect)


def test_nonlinear_length_on_relaxed_strips(strips, monkeypatch):
    """ℓ on the relaxed strips against an independent count (hand-written element F, neo-Hookean
    P = F − J⁻³ cof F and linear P = 2 tr ε I + 2ε); for the linear energy the general ratio path (an alias
    of the linear energy registered under another name, so the early return is not taken) gives ℓ = 0."""
    from dynfrac.model import ENERGIES
    from dynfrac.model.energies import StrainEnergy

    ells = {}
    for key, (p, setup, s) in strips.items():
        ells[key] = nonlinear_length(s.ux, s.uy, s.phi, p, H)
        if key[0] == "neo-hookean":
            assert ells[key] == pytest.approx(_hand_ell(s.ux, s.uy, s.phi), abs=1e-12), key
    lin = ENERGIES["linear"]
    monkeypatch.setitem(ENERGIES, "linear-alias", StrainEnergy("linear-alias", lin.energy, lin.stress, 2.0, "linear",
                                                                  "the linear energy under another name"))
    p, setup, s = strips[("linear", 1.0)]
    alias = ModelParameters(energy="linear-alias", e_c=0.1)
    r = nonlinearity_ratio(s.ux, s.uy, alias, H)
    assert np.max(r) < 1e-12
    assert nonlinear_length(s.ux, s.uy, s.phi, alias, H) == 0.0
    # and the same field is nonlinear in the neo-Hookean sense (it is not a trivially small strain)
    assert nonlinear_length(s.ux, s.uy, s.phi, ModelParameters(energy="neo-hookean"), H) > 0.5
    assert ells[("linear", 1.0)] == 0.0
    assert ells[("neo-hookean", 1.0)] > 0.5
    assert ells[("neo-hookean", 3.0)] > ells[("neo-hookean", 1.0)]


def _hand_ell(ux, uy, phi, h=H, jmin=0.2):
    """√(Δ² · #elements with mean φ > ½ and ‖P_NH − P_le‖/‖P_le‖ > ½), written from the SPEC alone."""
    def d(a, axis):  # corner differences averaged (element centred)
        if axis == 1:
            return 0.5 * ((a[:-1, 1:] - a[:-1, :-1]) + (a[1:, 1:] - a[1:, :-1])) / h
        return 0.5 * ((a[1:, :-1] - a[:-1, :-1]) + (a[1:, 1:] - a[:-1, 1:])) / h
    Fxx, Fxy, Fyx, Fyy = 1 + d(ux, 1), d(ux, 0), d(uy, 1), 1 + d(uy, 0)
    J = Fxx * Fyy - Fxy * Fyx
    assert J.min() > jmin  # the unregularised branch only, on these intact strips
    P = np.stack([Fxx - Fyy / J ** 3, Fxy + Fyx / J ** 3, Fyx + Fxy / J ** 3, Fyy - Fxx / J ** 3])
    exx, eyy, exy = Fxx - 1, Fyy - 1, 0.5 * (Fxy + Fyx)
    tr = exx + eyy
    Pl = np.stack([2 * tr + 2 * exx, 2 * exy, 2 * exy, 2 * tr + 2 * eyy])
    r = np.sqrt(((P - Pl) ** 2).sum(0)) / np.sqrt((Pl ** 2).sum(0))
    intact = 0.25 * (phi[:-1, :-1] + phi[1:, :-1] + phi[:-1, 1:] + phi[1:, 1:]) > 0.5
    return float(np.sqrt((intact & (r > 0.5)).sum() * h * h))


def test_eps_yy_far_ahead_is_the_grip_strain(strips):
    p, setup, s = strips[("linear", 1.0)]
    tip = locate_tip(s.phi, H, 0.0, setup.y0)
    d, e = eps_yy_ahead(s.ux, s.uy, H, tip.x, 0.0, y0=setup.y0)
    # a static crack: ε_yy > 0 ahead, concentrated at the tip, relaxing to the uniform grip strain
    assert np.all(e[d > 0.5] > 0)
    assert e[(d > 0.5)][0] > 1.5 * setup.strain
    far = d > 15.0
    assert np.allclose(e[far], setup.strain, rtol=0.02)
