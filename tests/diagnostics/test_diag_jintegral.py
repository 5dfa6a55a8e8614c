"""The dynamic J-integral against exact answers: zero without a singularity, G of the LEFM K-fields.

Grid: Δ = 0.2 ξ; the crack lies on y = 0 between two node rows (y = ±Δ/2), behind a tip at x = 0
(an element-centre column); the nodes of those two rows behind the tip are broken (φ = 0), so the
elements straddling the displacement jump carry no stress.
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dynfrac.diagnostics import lefm
from dynfrac.diagnostics.jintegral import (
    fracture_energy,
    gamma_from_dissipation,
    j_integral,
    snap_box,
    static_j_integral,
)
from dynfrac.model import DEGRADATIONS, ModelParameters

H = 0.2
N = 140  # nodes per side: x, y ∈ [−13.9, 13.9]
LINEAR = ModelParameters(energy="linear", kinetic="one")
BOXES = (4.0, 8.0, 16.0, 24.0)


def grid():
    x = (np.arange(N) - (N - 1) / 2) * H
    X, Y = np.meshgrid(x, x)
    return X, Y, x[0], x[0]


def cracked_phi(X, Y, side=+1):
    phi = np.ones_like(X)
    phi[(side * X < 0) & (np.abs(Y) < H)] = 0.0
    return phi


def state(phi, ux, uy, vx=None, vy=None):
    z = np.zeros_like(ux)
    return {"phi": phi, "ux": ux, "uy": uy, "vx": z if vx is None else vx, "vy": z if vy is None else vy}


@pytest.mark.parametrize("energy", ["linear", "neo-hookean"])
@pytest.mark.parametrize("v", [0.0, 0.5, 0.9])
def test_uniform_strain_no_crack_gives_zero(energy, v):
    X, Y, x0, y0 = grid()
    p = ModelParameters(energy=energy)
    H_ = np.array([[0.02, 0.01], [-0.005, 0.03]])  # ∂_j u_i, uniform
    ux, uy = H_[0, 0] * X + H_[0, 1] * Y, H_[1, 0] * X + H_[1, 1] * Y
    st = state(np.ones_like(X), ux, uy, -v * H_[0, 0] * np.ones_like(X), -v * H_[1, 0] * np.ones_like(X))
    for b in BOXES:
        J = j_integral(st, p, H, (0.3, -0.2), b, v, x0, y0)
        assert abs(J) < 1e-12
        assert abs(static_j_integral(ux, uy, st["phi"], p, H, (0.3, -0.2), b, x0, y0)) < 1e-12


def test_smooth_static_equilibrium_field_gives_zero_for_any_box():
    # u = ∇ψ with ψ = Re z⁴ harmonic: ∇·u = 0, ∇²u = 0, so the linear elastic field is in equilibrium
    X, Y, x0, y0 = grid()
    z = X + 1j * Y
    s = 1e-4
    ux, uy = s * (4 * z ** 3).real, -s * (4 * z ** 3).imag  # ∂ψ/∂x = Re ψ', ∂ψ/∂y = −Im ψ'
    phi = np.ones_like(X)
    for b in BOXES:
        J = static_j_integral(ux, uy, phi, LINEAR, H, (0.5, 0.7), b, x0, y0)
        # scale: U × perimeter at the box, U ~ (12 s r²)² with r = b/√2
        scale = (12 * s * b * b / 2) ** 2 * 4 * b
        assert abs(J) < 1e-3 * scale


def test_smooth_steady_dynamic_field_gives_zero():
    # a dilatational potential Re F(z_d), z_d = x + i α_d y, F = z³ solves the steady wave equation
    X, Y, x0, y0 = grid()
    v = 0.7
    ad = np.sqrt(1 - v * v / 4.0)
    zd = X + 1j * ad * Y
    s = 1e-3
    ux, uy = s * (3 * zd ** 2).real, -ad * s * (3 * zd ** 2).imag
    dxux, dxuy = s * (6 * zd).real, -ad * s * (6 * zd).imag
    st = state(np.ones_like(X), ux, uy, -v * dxux, -v * dxuy)
    for b in BOXES:
        J = j_integral(st, LINEAR, H, (0.0, 0.0), b, v, x0, y0)
        scale = v * (6 * s * b) ** 2 * 4 * b
        assert abs(J) < 1e-3 * scale


@pytest.mark.parametrize("K", [0.3, 1.0])
def test_static_K_field_equals_G_for_every_box(K):
    X, Y, x0, y0 = grid()
    ux, uy = lefm.williams_mode_i(X, Y, K)
    phi = cracked_phi(X, Y)
    G = lefm.energy_release_rate(K)
    assert G == pytest.approx(K * K / 3.0)  # 2D λ = 2μ: ν = 1/3, G = K²(1 − ν²)/E = K²/3μ
    Js = [static_j_integral(ux, uy, phi, LINEAR, H, (0.0, 0.0), b, x0, y0) for b in BOXES]
    assert np.allclose(Js, G, rtol=0.01)
    assert (max(Js) - min(Js)) / G < 0.005


@pytest.mark.parametrize("v", [0.3, 0.6, 0.87])
def test_steady_K_field_J_over_v_equals_dynamic_G(v):
    X, Y, x0, y0 = grid()
    K = 0.5
    ux, uy, vx, vy = lefm.steady_mode_i(X, Y, K, v)
    st = state(cracked_phi(X, Y), ux, uy, vx, vy)
    G = lefm.energy_release_rate(K, v)
    Js = np.array([j_integral(st, LINEAR, H, (0.0, 0.0), b, v, x0, y0) for b in BOXES])
    assert np.allclose(Js / v, G, rtol=0.01)
    assert np.ptp(Js / v) / G < 0.01
    assert fracture_energy(st, LINEAR, H, (0.0, 0.0), 8.0, v, x0, y0) == pytest.approx(G, rel=0.01)
    # the dynamic G differs from the static one by far more than the tolerance at these speeds
    assert abs(G / lefm.energy_release_rate(K) - 1) > 0.05


def test_left_moving_crack_positive_flux():
    # the mirror image x → −x of a right-moving crack: tip velocity −v, same Γ
    X, Y, x0, y0 = grid()
    K, v = 0.5, 0.6
    ux, uy, vx, vy = lefm.steady_mode_i(-X, Y, K, v)
    st = state(cracked_phi(X, Y, side=-1), -ux, uy, -vx, vy)
    G = lefm.energy_release_rate(K, v)
    J = j_integral(st, LINEAR, H, (0.0, 0.0), 8.0, -v, x0, y0)
    assert J / v == pytest.approx(G, rel=0.01)
    assert fracture_energy(st, LINEAR, H, (0.0, 0.0), 8.0, (-v, 0.0), x0, y0) == pytest.approx(G, rel=0.01)


def test_phase_field_energy_on_the_wake_subtracts_v_gamma0():
    # Behind the tip φ has a broken plateau |y| ≤ a and then the 1D equilibrium profile φ' = √w/ξ (KKL),
    # whose energy per unit crack length ∫(κ/2 φ'² + w e_c) dy is Γ0 (+ e_c per unit area of plateau).
    # Counting it in U lowers 𝒥 by v × that energy: 𝒥_full = v(Γ − Γ0) in a steady state.
    p = ModelParameters(energy="linear", degradation="kkl", kinetic="one", e_c=0.1)
    X, Y, x0, y0 = grid()
    kkl = DEGRADATIONS["kkl"].fn.py_func
    sol = solve_ivp(lambda y, f: [np.sqrt(max(kkl(min(f[0], 1.0))[2], 0.0))], (0, 14), [0.0],
                    dense_output=True, rtol=1e-10, atol=1e-12)
    a = 0.5  # on a node row, so the kink of the profile is resolved
    d = np.maximum(np.abs(Y) - a, 0.0)
    prof = np.clip(sol.sol(d.ravel())[0].reshape(Y.shape), 0.0, 1.0)
    phi = np.where(X < -2.0, prof, 1.0)  # the wake: crossed by the left side of the box only
    K, v = 0.5, 0.5
    ux, uy, vx, vy = lefm.steady_mode_i(X, Y, K, v)
    st = state(phi, ux, uy, vx, vy)
    j_el = j_integral(st, p, H, (0.0, 0.0), 16.0, v, x0, y0)
    j_all = j_integral(st, p, H, (0.0, 0.0), 16.0, v, x0, y0, phase_field_energy=True)
    assert (j_el - j_all) / v == pytest.approx(p.Gamma0 + 2 * a * p.ec, rel=0.01)


def test_box_must_fit():
    with pytest.raises(ValueError, match="does not fit"):
        snap_box((50, 50), H, (5.0, 5.0), 12.0)
    b = snap_box((140, 140), H, (0.0, 0.0), 8.0, -13.9, -13.9)
    assert b.side_x == pytest.approx(8.0) and b.side_y == pytest.approx(8.0)


@pytest.mark.parametrize("degradation,e_c,beta,Gamma0,inv_chi", [
    ("kkl", 0.1, 0.28, 0.2866301207, 0.056),  # Γ0 = 4·0.1·0.7165753, χ⁻¹ = 2βe_c
    ("modified", 0.05, 2.8, 0.4 / 3.0, 0.28),  # Γ0 = 4·0.05·2/3
])
def test_gamma_from_dissipation_analytic_profile(degradation, e_c, beta, Gamma0, inv_chi):
    """Γ = Γ0 + χ⁻¹ v ∫(∂_xφ)² dV against numbers typed in (not the code's own Γ0/χ): φ = ½(1 + tanh(x/w))
    has ∫(φ')² dx = 1/(3w), per unit length in y; a linear ramp of length L has 1/L."""
    p = ModelParameters(energy="linear", degradation=degradation, e_c=e_c, beta=beta)
    w, Ly = 1.5, 20.0
    x = np.arange(0, 60 + H / 2, H)
    y = np.arange(0, Ly + H / 2, H)
    phi = np.tile(0.5 * (1 + np.tanh((x - 30.0) / w)), (y.size, 1))
    # the node sum over ny rows covers ny·Δ in y
    integral = y.size * H / (3 * w)
    for v in (0.4, 0.9):
        g = gamma_from_dissipation(phi, p, H, v)
        # central differences: relative error ~ (Δ/w)² ≈ 0.5 % here
        assert g - Gamma0 == pytest.approx(inv_chi * v * integral, rel=0.01)
        assert g == pytest.approx(Gamma0 + inv_chi * v * integral, rel=0.005)
    assert gamma_from_dissipation(phi, p, H, 0.0) == pytest.approx(Gamma0, rel=1e-7)
    assert gamma_from_dissipation(phi, p, H, -0.4) == pytest.approx(gamma_from_dissipation(phi, p, H, 0.4))
    ramp = np.tile(np.clip((x - 20.0) / 10.0, 0.0, 1.0), (y.size, 1))  # ∂_xφ = 0.1 on 10ξ, kinks at nodes
    g = gamma_from_dissipation(ramp, p, H, 0.5)
    # the centred differences are exact on the ramp except at its two kink nodes, which see half the slope
    # (¼ of the square): Δ Σ = 0.01 (10 − Δ) + 2 · ¼ · 0.01 Δ
    assert g - Gamma0 == pytest.approx(inv_chi * 0.5 * y.size * H * (0.01 * 10.0 - 0.5 * 0.01 * H), rel=1e-6)
    # two fronts (e.g. the centred seed crack); the region keeps one
    two = np.minimum(phi, phi[:, ::-1])
    full = gamma_from_dissipation(two, p, H, 0.5)
    one = gamma_from_dissipation(two, p, H, 0.5, region=(30.1, 60.0, -1.0, 100.0))
    assert (full - p.Gamma0) == pytest.approx(2 * (one - p.Gamma0), rel=1e-6)
