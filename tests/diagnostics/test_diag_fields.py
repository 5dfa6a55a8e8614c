"""Nonlinear length ℓ, ε_yy ahead of the tip and the energy budget on synthetic fields."""
import numpy as np
import pytest

from dynfrac.diagnostics import lefm
from dynfrac.diagnostics.fields import (
    energy_budget,
    eps_yy_ahead,
    nonlinear_length,
    nonlinearity_ratio,
)
from dynfrac.kernels.common import State
from dynfrac.model import ModelParameters

H = 0.2
NH = ModelParameters(energy="neo-hookean")
LIN = ModelParameters(energy="linear")


def kfield_grid(n=120):
    x = (np.arange(n) - (n - 1) / 2) * H
    X, Y = np.meshgrid(x, x)
    phi = np.ones_like(X)
    phi[(X < 0) & (np.abs(Y) < H)] = 0.0
    return X, Y, phi, x[0]


def _nh_P_diag(a, b):
    """∂e/∂F of ½(F:F + J⁻² − 3) at F = diag(a, b), J ≥ J_min, by hand: P = F − J⁻³ cof F."""
    J = a * b
    return np.array([a - b / J ** 3, b - a / J ** 3])


@pytest.mark.parametrize("s", [0.01, 0.1, -0.2])
def test_ratio_uniform_uniaxial_strain_matches_hand_formula(s):
    x = np.arange(20) * H
    X, Y = np.meshgrid(x, x)
    r = nonlinearity_ratio(np.zeros_like(X), s * Y, NH, H)
    P = _nh_P_diag(1.0, 1.0 + s)
    Ple = np.array([2 * s, 4 * s])  # 2 tr ε I + 2 ε with ε = diag(0, s)
    expect = np.linalg.norm(P - Ple) / np.linalg.norm(Ple)
    assert np.allclose(r, expect, rtol=1e-10)


def test_ratio_vanishes_for_simple_shear():
    # F = [[1, γ], [0, 1]]: J = 1 and P_NH = F − cof F = [[0, γ], [γ, 0]] = P_le exactly
    x = np.arange(20) * H
    X, Y = np.meshgrid(x, x)
    r = nonlinearity_ratio(0.3 * Y, np.zeros_like(X), NH, H)
    assert np.max(np.abs(r)) < 1e-12


def test_linear_energy_has_zero_nonlinear_length(monkeypatch):
    """ℓ = 0 for the linear energy by the general path: ``nonlinearity_ratio`` returns zeros early when the
    energy *is* its own linearisation (by name), so the linear energy is registered here a second time under
    another name — then ∂e^nl/∂F = P − P_le is computed and must vanish to round-off. A ratio computed
    against a wrong linearisation (or a wrong norm) fails here; the early return alone is not tested."""
    from dynfrac.model import ENERGIES
    from dynfrac.model.energies import StrainEnergy

    lin = ENERGIES["linear"]
    monkeypatch.setitem(ENERGIES, "linear-alias", StrainEnergy("linear-alias", lin.energy, lin.stress, 2.0, "linear",
                                                                  "the linear energy under another name"))
    alias = ModelParameters(energy="linear-alias")
    X, Y, phi, x0 = kfield_grid()
    ux, uy = lefm.williams_mode_i(X, Y, 1.6)
    r = nonlinearity_ratio(ux, uy, alias, H)
    assert r.shape == (X.shape[0] - 1, X.shape[1] - 1)
    assert np.max(r) < 1e-12
    assert nonlinear_length(ux, uy, phi, alias, H) == 0.0
    assert np.all(nonlinearity_ratio(ux, uy, LIN, H) == 0.0)
    assert nonlinear_length(ux, uy, phi, LIN, H) == 0.0
    assert nonlinear_length(ux, uy, phi, NH, H) > 1.0  # the same field is strongly nonlinear for NH
    # the general path is not blind: an alias of the neo-Hookean energy reproduces its ratio exactly
    nh = ENERGIES["neo-hookean"]
    monkeypatch.setitem(ENERGIES, "nh-alias", StrainEnergy("nh-alias", nh.energy, nh.stress, 2.0, "linear-alias", ""))
    assert np.array_equal(nonlinearity_ratio(ux, uy, ModelParameters(energy="nh-alias"), H),
                          nonlinearity_ratio(ux, uy, NH, H))


def test_length_is_sqrt_of_intact_area():
    # uniaxial compression s = −0.3 (ratio 0.82 > ½) everywhere; intact only in a 31 × 21-node patch
    x = np.arange(80) * H
    X, Y = np.meshgrid(x, x)
    uy = -0.3 * Y
    phi = np.zeros_like(X)
    phi[10:31, 20:51] = 1.0  # rows 10..30, columns 20..50
    ell = nonlinear_length(np.zeros_like(X), uy, phi, NH, H)
    # elements with corner-mean φ > ½ lie wholly inside the patch: 30 × 20 of them
    assert ell == pytest.approx(np.sqrt(30 * 20) * H, rel=1e-12)
    # small strain: nothing counts
    assert nonlinear_length(np.zeros_like(X), -0.01 * Y, phi, NH, H) == 0.0


def test_length_grows_with_load_for_neo_hookean():
    X, Y, phi, x0 = kfield_grid()
    win = (-8.0, 8.0, -8.0, 8.0)
    ells = []
    for K in (0.3, 0.5, 0.8, 1.2, 1.6):
        ux, uy = lefm.williams_mode_i(X, Y, K)
        ells.append(nonlinear_length(ux, uy + 0.01 * Y, phi, NH, H, region=win, x0=x0, y0=x0))
    assert ells[0] == 0.0
    assert all(b > a for a, b in zip(ells[1:], ells[2:]))
    assert ells[1] > 0.0
    # the broken crack band is excluded: with φ = 0 everywhere ℓ = 0
    assert nonlinear_length(ux, uy, np.zeros_like(phi), NH, H) == 0.0


def test_eps_yy_exact_for_linear_profile_on_node_row():
    nx, ny = 60, 41
    x0, y0 = 100.0, -4.0  # node row 20 is y = 0
    X = x0 + np.arange(nx)[None, :] * H
    Y = y0 + np.arange(ny)[:, None] * H + 0 * X
    a, b = 0.01, -0.002
    uy = Y * (a + b * (X - x0))
    ux = 0.003 * X * Y
    tip = x0 + 3.3
    d, e = eps_yy_ahead(ux, uy, H, tip, 0.0, x0=x0, y0=y0)
    xc = x0 + (np.arange(nx - 1) + 0.5) * H
    keep = xc >= tip
    assert np.allclose(d, xc[keep] - tip)
    assert np.allclose(e, a + b * (xc[keep] - x0), atol=1e-14)
    assert d.min() >= 0.0
    d2, _ = eps_yy_ahead(ux, uy, H, tip, 0.0, x0=x0, y0=y0, behind=1.0)
    assert d2.min() == pytest.approx(d.min() - 1.0, abs=H)
    with pytest.raises(ValueError):
        eps_yy_ahead(ux, uy, H, tip, 50.0, x0=x0, y0=y0)


@pytest.mark.parametrize("v,sign", [(0.5, +1), (0.87, -1)])
def test_eps_yy_ahead_of_steady_crack_sign_and_values(v, sign):
    # ℓ = 0, c_d = 2: the singular ε_yy(x > 0, 0) is negative above v = 0.732 c_s (Appendix C)
    n = 121  # node row at y = 0
    x = (np.arange(n) - (n - 1) / 2) * H
    X, Y = np.meshgrid(x + 0.1, x)  # tip at x = 0 between columns
    ux, uy, _, _ = lefm.steady_mode_i(X, Y, 1.0, v)
    d, e = eps_yy_ahead(ux, uy, H, 0.0, 0.0, x0=x[0] + 0.1, y0=x[0])
    m = (d > 1.0) & (d < 10.0)
    assert np.all(np.sign(e[m]) == sign)
    eps = 1e-6
    m = (d > 2.0) & (d < 10.0)  # the stencil's error is O((Δ/x)²)
    exact = (lefm.steady_mode_i(d[m], eps, 1.0, v)[1] - lefm.steady_mode_i(d[m], -eps, 1.0, v)[1]) / (2 * eps)
    assert np.allclose(e[m], exact, rtol=0.015)


def _hand_energies(phi, ux, uy, vx, vy, degradation, energy, ec=0.1, g_delta=1e-2, h=H):
    """T, U_strain, U_grad, U_w written from SPEC §discretisation alone (explicit loops over elements)."""
    if degradation == "kkl":
        g = lambda p: 4 * p ** 3 - 3 * p ** 4  # noqa: E731
        w = lambda p: 1 - g(p)  # noqa: E731
    else:
        g = lambda p: p ** 4  # noqa: E731
        w = lambda p: 1 - p  # noqa: E731
    f = lambda p: (g(p) + g_delta) / (1 + g_delta)  # noqa: E731
    ny, nx = phi.shape
    T = sum(0.5 * f(phi[j, i]) * (vx[j, i] ** 2 + vy[j, i] ** 2) for j in range(ny) for i in range(nx)) * h * h
    Us = 0.0
    for j in range(ny - 1):
        for i in range(nx - 1):
            c = [(j, i), (j, i + 1), (j + 1, i), (j + 1, i + 1)]
            dx = lambda a: ((a[j, i + 1] - a[j, i]) + (a[j + 1, i + 1] - a[j + 1, i])) / (2 * h)  # noqa: E731
            dy = lambda a: ((a[j + 1, i] - a[j, i]) + (a[j + 1, i + 1] - a[j, i + 1])) / (2 * h)  # noqa: E731
            Fxx, Fxy, Fyx, Fyy = 1 + dx(ux), dy(ux), dx(uy), 1 + dy(uy)
            if energy == "linear":
                exx, eyy, exy = Fxx - 1, Fyy - 1, 0.5 * (Fxy + Fyx)
                e = (exx + eyy) ** 2 + exx ** 2 + eyy ** 2 + 2 * exy ** 2
            else:
                J = Fxx * Fyy - Fxy * Fyx
                assert J > 0.2
                e = 0.5 * (Fxx ** 2 + Fxy ** 2 + Fyx ** 2 + Fyy ** 2 + 1 / J ** 2 - 3)
            Us += np.mean([g(phi[k]) for k in c]) * e * h * h
    kappa = 2 * ec
    Ug = 0.5 * kappa * (np.sum((phi[1:] - phi[:-1]) ** 2) + np.sum((phi[:, 1:] - phi[:, :-1]) ** 2))
    Uw = ec * h * h * sum(w(p) for p in phi.ravel())
    return {"T": T, "U_strain": Us, "U_grad": Ug, "U_w": Uw, "U": Us + Ug + Uw}


@pytest.mark.parametrize("energy,degradation", [("neo-hookean", "kkl"), ("linear", "modified")])
def test_energy_budget_matches_hand_energies(energy, degradation):
    """energy_budget (and the scheme's discrete_energies under it) against energies written independently
    from the SPEC on a random state, and on a uniform state in closed form."""
    rng = np.random.default_rng(0)
    ny, nx = 9, 12
    arrays = {k: 0.01 * rng.standard_normal((ny, nx)) for k in ("ux", "uy", "vx", "vy")}
    arrays["phi"] = rng.uniform(0.2, 1.0, (ny, nx))
    p = ModelParameters(energy=energy, degradation=degradation, e_c=0.1, g_delta=1e-2)
    out = energy_budget(arrays, p, H)
    ref = _hand_energies(arrays["phi"], arrays["ux"], arrays["uy"], arrays["vx"], arrays["vy"], degradation, energy)
    for k, val in ref.items():
        assert out[k] == pytest.approx(val, rel=1e-12), k
    assert out["E"] == pytest.approx(ref["T"] + ref["U"], rel=1e-12)
    assert "total" not in out
    z = np.zeros((ny, nx))
    s = State(arrays["phi"], arrays["ux"], arrays["uy"], arrays["vx"], arrays["vy"], z, z.copy(), dissipated=0.7)
    out_s = energy_budget(s, p, H)
    assert out_s["dissipated"] == 0.7 and out_s["total"] == pytest.approx(ref["T"] + ref["U"] + 0.7, rel=1e-12)
    # closed form: φ = ½ everywhere, uniform strain ε_yy = s and velocity (a, b)
    sy, a, b = 0.03, 0.2, -0.1
    x = np.arange(nx) * H
    y = np.arange(ny) * H
    X, Y = np.meshgrid(x, y)
    half = {"phi": np.full((ny, nx), 0.5), "ux": 0 * X, "uy": sy * Y, "vx": a + 0 * X, "vy": b + 0 * X}
    out = energy_budget(half, p, H)
    g = 4 * 0.5 ** 3 - 3 * 0.5 ** 4 if degradation == "kkl" else 0.5 ** 4
    w = 1 - g if degradation == "kkl" else 0.5
    e = 2 * sy * sy if energy == "linear" else 0.5 * ((1 + sy) ** 2 + (1 + sy) ** -2 - 2)
    assert out["T"] == pytest.approx(0.5 * (g + 1e-2) / 1.01 * (a * a + b * b) * nx * ny * H * H, rel=1e-13)
    assert out["U_strain"] == pytest.approx(g * e * (nx - 1) * (ny - 1) * H * H, rel=1e-12)
    assert out["U_grad"] == 0.0
    assert out["U_w"] == pytest.approx(w * 0.1 * nx * ny * H * H, rel=1e-13)
