"""Wave speeds of the prestretched far field (dynfrac.model.waves) against independent computations.

1. Linear energy (c_d = 2c_s): c_R is the root of the classical Rayleigh equation
   (2 − ξ)² = 4√(1 − ξ)√(1 − ξ/4), ξ = (c_R/c_s)², solved here from scratch (0.93252).
2. Neo-Hookean at 0–25 % strain: a direct search for the zero of the complex 2 × 2 traction
   determinant built from the full 4 × 4 tangent modulus (quartic in p by a companion matrix, no
   orthotropy assumed, no closed form).
3. Neo-Hookean at 7 % and 16 %: the long-wave speed of the lowest mode of the discrete lattice's own
   quadratic energy (element-centred F from four corners, as the scheme) on a free strip, Bloch-periodic
   in x — the surface wave of the dead-loaded half-space the run integrates.
"""
import math

import numpy as np
import pytest
from scipy.linalg import eig_banded, null_space
from scipy.optimize import brentq, minimize_scalar

from dynfrac.model.stability import tangent_modulus
from dynfrac.model.waves import (
    far_field_speeds,
    incremental_moduli,
    rayleigh_speed,
    shear_speed,
)


def _classical_rayleigh(cd):
    k2 = 1.0 / (cd * cd)

    def f(xi):
        return (2.0 - xi) ** 2 - 4.0 * math.sqrt(1.0 - xi) * math.sqrt(1.0 - xi * k2)

    return math.sqrt(brentq(f, 1e-6, 1.0 - 1e-12, xtol=1e-15))


def test_linear_rayleigh_speed_is_classical_root():
    ref = _classical_rayleigh(2.0)
    assert ref == pytest.approx(0.93252, abs=1e-5)
    for s in (0.0, 0.07, 0.16):
        assert rayleigh_speed("linear", s) == pytest.approx(ref, abs=1e-9)
        assert shear_speed("linear", s) == pytest.approx(1.0, abs=1e-9)


def test_neo_hookean_moduli_closed_form():
    for s in (0.0, 0.07, 0.16):
        lam = 1.0 + s
        a = incremental_moduli("neo-hookean", s)
        assert a["a11"] == pytest.approx(1 + 3 / lam**2, rel=1e-7)
        assert a["a22"] == pytest.approx(1 + 3 / lam**4, rel=1e-7)
        assert a["a12"] == pytest.approx(2 / lam**3, rel=1e-7)
        assert a["ac"] == pytest.approx(1 / lam**3, rel=1e-7)
        assert a["a55"] == pytest.approx(1.0, rel=1e-7) and a["a66"] == pytest.approx(1.0, rel=1e-7)


def _direct_rayleigh(energy, s, j_min=0.2):
    """Zero of |det[t⁽¹⁾ t⁽²⁾]| for unit mode vectors, from the full tangent modulus (no orthotropy used)."""
    C = tangent_modulus(energy, (1.0, 0.0, 0.0, 1.0 + s), j_min, h=1e-5)
    ix = {("x", "x"): 0, ("x", "y"): 1, ("y", "x"): 2, ("y", "y"): 3}

    def A(i, al, j, be):
        return C[ix[(i, al)], ix[(j, be)]]

    comp = ("x", "y")
    Q = np.array([[A(i, "x", j, "x") for j in comp] for i in comp])
    R = np.array([[A(i, "x", j, "y") for j in comp] for i in comp])
    T = np.array([[A(i, "y", j, "y") for j in comp] for i in comp])
    Ti = np.linalg.inv(T)

    def det(v):
        M0 = Q - v * v * np.eye(2)
        M1 = R + R.T
        comp_m = np.block([[np.zeros((2, 2)), np.eye(2)], [-Ti @ M0, -Ti @ M1]])
        ps = np.linalg.eigvals(comp_m)
        ps = ps[ps.imag > 1e-12]
        if ps.size != 2:
            return np.inf
        cols = []
        for p in ps:
            M = M0 + p * M1 + p * p * T
            U = null_space(M, rcond=1e-8)
            if U.shape[1] == 0:
                w, V = np.linalg.eig(M)
                U = V[:, [np.argmin(np.abs(w))]]
            u = U[:, 0] / np.linalg.norm(U[:, 0])
            cols.append((R.T + p * T) @ u)
        return abs(np.linalg.det(np.column_stack(cols)))

    v_lim = math.sqrt(min(Q[0, 0], Q[1, 1]))
    vs = np.linspace(0.5, v_lim * (1 - 1e-6), 800)
    d = np.array([det(v) for v in vs])
    k = int(np.argmin(d))
    r = minimize_scalar(det, bounds=(vs[max(k - 1, 0)], vs[min(k + 1, vs.size - 1)]), method="bounded",
                        options={"xatol": 1e-12})
    assert r.fun < 1e-6 * np.max(d[np.isfinite(d)])  # |D| has a V-shaped zero
    return float(r.x)


@pytest.mark.parametrize("s", [0.0, 0.03, 0.07, 0.16, 0.25])
def test_neo_hookean_rayleigh_matches_direct_determinant(s):
    assert rayleigh_speed("neo-hookean", s) == pytest.approx(_direct_rayleigh("neo-hookean", s), abs=2e-6)


def _lattice_surface_speed(energy, s, wavelength, ny=700, spacing=1.0, j_min=0.2):
    """ω/k of the lowest mode of the discrete quadratic energy ½ Δ² Σ_e δF_e : C : δF_e (strip of ny rows,
    free top and bottom, Bloch wave number k along x; surface rows carry half a node's mass)."""
    C = tangent_modulus(energy, (1.0, 0.0, 0.0, 1.0 + s), j_min, h=1e-5)
    h = spacing
    k = 2 * np.pi / wavelength
    e = np.exp(1j * k * h)
    n = 2 * ny
    # local operator of one element on the dofs (u_x, u_y) of its lower and upper node rows
    B = np.zeros((4, 4), dtype=complex)  # rows: Fxx, Fxy, Fyx, Fyy; columns: ux_j, uy_j, ux_j+1, uy_j+1
    for comp, (rx, ry) in enumerate(((0, 1), (2, 3))):  # u_x → (Fxx, Fxy), u_y → (Fyx, Fyy)
        B[rx, comp] = B[rx, 2 + comp] = (e - 1) / (2 * h)  # ∂_x
        B[ry, comp] = -(1 + e) / (2 * h)  # ∂_y
        B[ry, 2 + comp] = (1 + e) / (2 * h)
    Ke = h * h * (B.conj().T @ C @ B)
    K = np.zeros((n, n), dtype=complex)
    for j in range(ny - 1):
        K[2 * j:2 * j + 4, 2 * j:2 * j + 4] += Ke
    m = np.full(n, h * h)
    m[[0, 1, n - 2, n - 1]] *= 0.5
    S = K / np.sqrt(np.outer(m, m))
    band = np.zeros((4, n), dtype=complex)  # upper banded storage of the Hermitian matrix (bandwidth 3)
    for d in range(4):
        band[3 - d, d:] = np.diagonal(S, d)
    w2 = eig_banded(band, eigvals_only=True, select="i", select_range=(0, 1))
    return float(np.sqrt(np.mean(w2)) / k)


@pytest.mark.parametrize("s", [0.07, 0.16])
def test_neo_hookean_rayleigh_matches_discrete_lattice_dispersion(s):
    # c(k) = c_R + a k² + …: Richardson extrapolation from two long wavelengths
    c1 = _lattice_surface_speed("neo-hookean", s, 60.0)
    c2 = _lattice_surface_speed("neo-hookean", s, 120.0)
    c0 = c2 + (c2 - c1) / 3.0
    assert abs(c2 - c1) < 5e-3  # long-wave regime
    assert rayleigh_speed("neo-hookean", s) == pytest.approx(c0, abs=5e-5)


def test_lattice_check_sees_the_linear_rayleigh_speed():
    # the same lattice check for the linear energy reproduces the classical root (validates the check itself)
    c1 = _lattice_surface_speed("linear", 0.0, 60.0)
    c2 = _lattice_surface_speed("linear", 0.0, 120.0)
    assert c2 + (c2 - c1) / 3.0 == pytest.approx(0.932526, abs=5e-5)


def test_neo_hookean_prestretch_raises_c_R_but_not_c_s():
    sp = {s: far_field_speeds("neo-hookean", s) for s in (0.0, 0.07, 0.16)}
    assert sp[0.0]["c_R_prestretched"] == pytest.approx(0.93252, abs=1e-5)
    assert sp[0.07]["c_R_prestretched"] == pytest.approx(0.9595, abs=5e-4)
    assert sp[0.16]["c_R_prestretched"] == pytest.approx(0.9786, abs=5e-4)
    for s in sp:
        assert sp[s]["c_s_prestretched"] == pytest.approx(1.0, abs=1e-7)
    assert sp[0.16]["c_d_prestretched"] < sp[0.0]["c_d_prestretched"]
