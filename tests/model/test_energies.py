"""Pointwise constitutive law: strain energies, degradation and kinetic functions.

Every entry of the registries (ENERGIES, DEGRADATIONS, KINETICS) is iterated,
so a newly registered function is covered without editing this file.

Derivatives are checked against central finite differences of the energy
itself; the finite-difference stencil is kept away from the branch points of
the regularised neo-Hookean energy (J = J_min and J = 0), where e is only C¹.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from dynfrac.model import DEGRADATIONS, ENERGIES, KINETICS
from dynfrac.model.energies import inv_j2

J_MIN = 0.2
FD_H = 1e-6
RNG_SEED = 20240611


def _F_with_det(rng, target_J):
    """A random 2×2 F with det F = target_J (any sign), entries O(1)."""
    while True:
        A = rng.normal(size=(2, 2)) + np.eye(2)
        d = np.linalg.det(A)
        if abs(d) > 0.05:
            break
    if np.sign(d) != np.sign(target_J) and target_J != 0.0:
        A = A[::-1].copy()  # swapping rows flips the sign of det
        d = -d
    A *= math.sqrt(abs(target_J) / abs(d))
    return A


def _random_F(rng, branch):
    """Random F in a named branch of inv_j2, away from the branch points."""
    if branch == "near_identity":
        return np.eye(2) + 0.3 * rng.normal(size=(2, 2))
    lo, hi = {"J>=Jmin": (J_MIN + 0.02, 2.5), "0<=J<Jmin": (0.01, J_MIN - 0.01), "J<0": (-1.5, -0.01)}[branch]
    while True:
        F = _F_with_det(rng, rng.uniform(lo, hi))
        J = np.linalg.det(F)
        if lo <= J <= hi:
            return F


def _fd_stress(energy_fn, F, h=FD_H):
    P = np.empty((2, 2))
    for a in range(2):
        for b in range(2):
            Fp, Fm = F.copy(), F.copy()
            Fp[a, b] += h
            Fm[a, b] -= h
            P[a, b] = (energy_fn(*Fp.ravel(), J_MIN) - energy_fn(*Fm.ravel(), J_MIN)) / (2 * h)
    return P


def _branches_for(name):
    # every energy is tested near the identity and at large deformations of each J branch
    return ["near_identity", "J>=Jmin", "0<=J<Jmin", "J<0"]


CASES = [(name, br) for name in ENERGIES for br in _branches_for(name)]


@pytest.mark.parametrize("name,branch", CASES)
def test_stress_is_derivative_of_energy(name, branch):
    """P = ∂e/∂F (all four components) by central differences, compiled functions."""
    en = ENERGIES[name]
    rng = np.random.default_rng([RNG_SEED, CASES.index((name, branch))])
    worst = 0.0
    for _ in range(40):
        F = _random_F(rng, branch)
        P = np.array(en.stress(*F.ravel(), J_MIN)).reshape(2, 2)
        P_fd = _fd_stress(en.energy, F)
        scale = 1.0 + np.abs(P).max()
        worst = max(worst, np.abs(P - P_fd).max() / scale)
    # measured: ≤ 1e-9 (FD truncation h² e''' and round-off ε e/h)
    assert worst < 1e-6, f"{name} [{branch}]: max relative error of ∂e/∂F = {worst:.3g}"


@pytest.mark.parametrize("name", list(ENERGIES))
def test_py_func_matches_compiled(name):
    en = ENERGIES[name]
    rng = np.random.default_rng(7)
    for branch in _branches_for(name):
        F = _random_F(rng, branch).ravel()
        assert en.energy.py_func(*F, J_MIN) == pytest.approx(en.energy(*F, J_MIN), rel=1e-13, abs=1e-13)
        np.testing.assert_allclose(en.stress.py_func(*F, J_MIN), en.stress(*F, J_MIN), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("name", list(ENERGIES))
def test_reference_state_is_stress_free(name):
    en = ENERGIES[name]
    assert en.energy(1.0, 0.0, 0.0, 1.0, J_MIN) == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(en.stress(1.0, 0.0, 0.0, 1.0, J_MIN), 0.0, atol=1e-15)


@pytest.mark.parametrize("name", list(ENERGIES))
def test_small_strain_limit_is_its_linearisation(name):
    """e(I + εH) − e_lin(I + εH) = O(ε³): the registered linearisation is the true one."""
    en, lin = ENERGIES[name], ENERGIES[ENERGIES[name].linearisation]
    rng = np.random.default_rng(11)
    H = rng.normal(size=(2, 2))
    diffs = []
    for eps in (1e-2, 5e-3):
        F = (np.eye(2) + eps * H).ravel()
        diffs.append(abs(en.energy(*F, J_MIN) - lin.energy(*F, J_MIN)))
        # quadratic part must agree: the difference is much smaller than e itself
        assert diffs[-1] < 0.1 * abs(lin.energy(*F, J_MIN))
    if diffs[0] > 1e-14:
        # halving ε divides an O(ε³) remainder by ≈ 8
        assert diffs[0] / diffs[1] > 6.0, diffs


@pytest.mark.parametrize("name", list(ENERGIES))
def test_dilatational_wave_speed(name):
    """c_d² = ∂²e/∂F_xx² at F = I (ρ = μ = 1), matching the registered c_d."""
    en = ENERGIES[name]
    s = 1e-4
    e = lambda a: en.energy(1.0 + a, 0.0, 0.0, 1.0, J_MIN)  # noqa: E731
    c_d2 = (e(s) - 2 * e(0.0) + e(-s)) / s**2
    assert math.sqrt(c_d2) == pytest.approx(en.c_d, rel=1e-5)
    # and the shear speed is c_s = 1 for every energy (units): ∂²e/∂F_yx² = 1
    e2 = lambda a: en.energy(1.0, 0.0, a, 1.0, J_MIN)  # noqa: E731
    assert (e2(s) - 2 * e2(0.0) + e2(-s)) / s**2 == pytest.approx(1.0, rel=1e-5)


# --- neo-Hookean specifics ----------------------------------------------------


def test_neo_hookean_unregularised_branch_is_the_paper_formula():
    en = ENERGIES["neo-hookean"]
    rng = np.random.default_rng(3)
    for _ in range(50):
        F = _random_F(rng, "J>=Jmin")
        J = np.linalg.det(F)
        e_paper = 0.5 * (np.sum(F * F) + 1.0 / J**2 - 3.0)
        cof = np.array([[F[1, 1], -F[1, 0]], [-F[0, 1], F[0, 0]]])
        P_paper = F - J**-3 * cof
        assert en.energy(*F.ravel(), J_MIN) == pytest.approx(e_paper, rel=1e-12)
        np.testing.assert_allclose(np.reshape(en.stress(*F.ravel(), J_MIN), (2, 2)), P_paper, rtol=1e-12, atol=1e-12)


def test_neo_hookean_regularised_branch_is_the_paper_formula():
    en = ENERGIES["neo-hookean"]
    rng = np.random.default_rng(4)
    for _ in range(50):
        F = _random_F(rng, "0<=J<Jmin")
        J = np.linalg.det(F)
        e_paper = 0.5 * (np.sum(F * F) + 8.0 / (J + J_MIN) ** 2 - 1.0 / J_MIN**2 - 3.0)
        assert en.energy(*F.ravel(), J_MIN) == pytest.approx(e_paper, rel=1e-12)


@pytest.mark.parametrize("J0", [J_MIN, 0.0])
def test_inv_j2_is_C1_at_branch_points(J0):
    """Value and slope of the regularised 1/J² agree from both sides of J_min and 0."""
    for eps in (1e-7, 1e-9):
        hl, dl = inv_j2(J0 - eps, J_MIN)
        hr, dr = inv_j2(J0 + eps, J_MIN)
        scale_d = abs(dl) + 1.0
        # value: continuous (difference only from the slope, 2 ε |h'|)
        assert abs(hr - hl) <= 2.5 * eps * scale_d
        # slope: continuous (difference only from the curvature, 2 ε |h''| with |h''| ≤ 48/J_min⁴)
        assert abs(dr - dl) <= 2.5 * eps * 48.0 / J_MIN**4 + 1e-12 * scale_d
    # exact one-sided limits of the formulas
    h_b, d_b = inv_j2(J0, J_MIN)
    if J0 == J_MIN:
        assert h_b == pytest.approx(1.0 / J_MIN**2, rel=1e-14)
        assert d_b == pytest.approx(-2.0 / J_MIN**3, rel=1e-14)
    else:
        assert h_b == pytest.approx(7.0 / J_MIN**2, rel=1e-14)
        assert d_b == pytest.approx(-16.0 / J_MIN**3, rel=1e-14)


def test_inv_j2_slope_is_derivative():
    for J in np.concatenate([np.linspace(-2.0, -0.01, 9), np.linspace(0.01, 0.19, 9), np.linspace(0.21, 3.0, 9)]):
        h = 1e-6
        fd = (inv_j2(J + h, J_MIN)[0] - inv_j2(J - h, J_MIN)[0]) / (2 * h)
        assert inv_j2(J, J_MIN)[1] == pytest.approx(fd, rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("J0", [J_MIN, 0.0])
def test_neo_hookean_energy_and_stress_continuous_across_branch_points(J0):
    """Along a path F(t) whose det crosses J0, e and P have no jump (e is C¹ in F)."""
    en = ENERGIES["neo-hookean"]
    rng = np.random.default_rng(5)
    for _ in range(10):
        F0 = _F_with_det(rng, 0.5)
        # F(s) = diag(1, s) F0-scaled: det is linear in s, crosses J0 at s0
        B = F0 / math.sqrt(0.5)  # det B = 1
        # F = diag(1, t) B has det = t
        for eps in (1e-6, 1e-8):
            Fl = np.diag([1.0, J0 - eps]) @ B
            Fr = np.diag([1.0, J0 + eps]) @ B
            el, er = en.energy(*Fl.ravel(), J_MIN), en.energy(*Fr.ravel(), J_MIN)
            Pl = np.array(en.stress(*Fl.ravel(), J_MIN))
            Pr = np.array(en.stress(*Fr.ravel(), J_MIN))
            scaleP = 1.0 + np.abs(Pl).max()
            assert abs(er - el) <= 4 * eps * scaleP * (1 + np.abs(B).max()) ** 2
            # a kink in e (a jump in P) would be O(1); C¹ leaves O(ε e'')
            assert np.abs(Pr - Pl).max() <= 4 * eps * (48.0 / J_MIN**4) * (1 + np.abs(B).max()) ** 3


def test_neo_hookean_finite_for_inverted_elements():
    """Fully inverted elements (J ≪ −J_min) keep finite energy and stress (no divergence at −J_min)."""
    en = ENERGIES["neo-hookean"]
    for J in (-J_MIN, -0.5, -1.0, -5.0):
        F = np.array([[1.0, 0.0], [0.0, J]])
        e = en.energy(*F.ravel(), J_MIN)
        P = en.stress(*F.ravel(), J_MIN)
        assert math.isfinite(e) and all(math.isfinite(p) for p in P)
        assert e > 0.0


# --- degradation and kinetic functions ----------------------------------------

PHIS = np.linspace(0.0, 1.0, 41)


@pytest.mark.parametrize("name", list(DEGRADATIONS))
def test_degradation_end_values(name):
    fn = DEGRADATIONS[name].fn
    g0, _, w0, _ = fn(0.0)
    g1, _, w1, _ = fn(1.0)
    assert g0 == pytest.approx(0.0, abs=1e-15)
    assert g1 == pytest.approx(1.0, abs=1e-15)
    assert w0 == pytest.approx(1.0, abs=1e-15)
    assert w1 == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("name", list(DEGRADATIONS))
def test_degradation_derivatives(name):
    fn = DEGRADATIONS[name].fn
    h = 1e-6
    for p in PHIS[1:-1]:
        g, dg, w, dw = fn(p)
        gp, _, wp, _ = fn(p + h)
        gm, _, wm, _ = fn(p - h)
        assert dg == pytest.approx((gp - gm) / (2 * h), rel=1e-7, abs=1e-8)
        assert dw == pytest.approx((wp - wm) / (2 * h), rel=1e-7, abs=1e-8)


@pytest.mark.parametrize("name", list(DEGRADATIONS))
def test_degradation_vectorised_py_func(name):
    """The reference backend calls ``.py_func`` on whole arrays: same values as the compiled scalar."""
    fn = DEGRADATIONS[name].fn
    arr = fn.py_func(PHIS)
    for k in range(4):
        assert np.shape(arr[k]) == PHIS.shape
        np.testing.assert_allclose(arr[k], [fn(p)[k] for p in PHIS], rtol=1e-14, atol=1e-15)


KIN_CASES = [(d, k, gd) for d in DEGRADATIONS for k in KINETICS for gd in (0.0, 1e-6, 1e-3, 0.1)]


@pytest.mark.parametrize("degr,kin,gd", KIN_CASES)
def test_kinetic_derivative_and_floor(degr, kin, gd):
    """f' = df/dφ by central differences; f(1) = 1 (intact mass ρ); floor(g_δ) = min f on [0, 1]."""
    dfn, kfn = DEGRADATIONS[degr].fn, KINETICS[kin].fn
    f_of = lambda p: kfn(*dfn(p)[:2], gd)  # noqa: E731
    h = 1e-6
    for p in PHIS[1:-1]:
        f, df = f_of(p)
        fd = (f_of(p + h)[0] - f_of(p - h)[0]) / (2 * h)
        assert df == pytest.approx(fd, rel=1e-7, abs=1e-8)
    assert f_of(1.0)[0] == pytest.approx(1.0, abs=1e-14)
    fs = np.array([f_of(p)[0] for p in np.linspace(0.0, 1.0, 2001)])
    assert KINETICS[kin].floor(gd) == pytest.approx(fs.min(), rel=1e-12, abs=1e-15)
    # vectorised py_func path used by the reference backend
    g, dg, _, _ = dfn.py_func(PHIS)
    fv, dfv = kfn.py_func(g, dg, gd)
    np.testing.assert_allclose(fv, [f_of(p)[0] for p in PHIS], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(np.broadcast_to(dfv, PHIS.shape), [f_of(p)[1] for p in PHIS], rtol=1e-14, atol=1e-15)
