"""The discrete scheme is the exact gradient of the discrete energy (SPEC "The discretisation").

With U_h = discrete_energies(...) (Σ_elements g_e e(F_e) Δ² + Σ_edges ½κ(Δφ)² + Σ_nodes w e_c Δ²)
and T_h = Σ_nodes ½ f |v|² Δ², at every interior node:

  ∇·P            = −∂U_strain/∂u / Δ²
  g'(φ) e_node   =  ∂U_strain/∂φ / Δ²
  κ ∇²φ          = −∂U_grad/∂φ  / Δ²
  w'(φ) e_c      =  ∂U_w/∂φ     / Δ²

and so the phase-field rate of the stepper is G = ∂(T_h − U_h)/∂φ / Δ² and its acceleration
satisfies f(φ_{n+1}) a_n + ḟ v_n = −∂U_strain(u_n, φ_{n+1})/∂u / Δ². All right-hand sides are
central finite differences of the energy functional itself.
"""
from __future__ import annotations

import numpy as np
import pytest

from dynfrac.kernels import Boundaries, Grid, State, make_stepper
from dynfrac.kernels.pointwise import energy_on, stress_on
from dynfrac.kernels.operators import corner_mean, discrete_energies, divergence, element_F, laplacian, node_mean
from dynfrac.model import DEGRADATIONS, ENERGIES, KINETICS, ModelParameters

GRID = Grid(11, 9, 0.2)  # nx ≠ ny so that a transposed index cannot pass
H_FD = 1e-6
J_MIN = 0.2


def _random_state(seed, grad_amp=0.1, phi_lo=0.2, v_amp=0.0):
    """φ ∈ (phi_lo, 1), u with |∇u| ≈ grad_amp (0.05–0.2 for the default), optional v."""
    rng = np.random.default_rng(seed)
    s = State.zeros(GRID)
    shape = GRID.shape
    s.phi[...] = rng.uniform(phi_lo, 1.0, shape)
    # a smooth stretch plus node noise: gradients of both sizes
    y = np.arange(GRID.ny)[:, None] * GRID.spacing
    x = np.arange(GRID.nx)[None, :] * GRID.spacing
    s.ux[...] = 0.05 * y + grad_amp * GRID.spacing * rng.standard_normal(shape)
    s.uy[...] = 0.08 * y - 0.03 * x + grad_amp * GRID.spacing * rng.standard_normal(shape)
    if v_amp:
        s.vx[...] = v_amp * rng.standard_normal(shape)
        s.vy[...] = v_amp * rng.standard_normal(shape)
    return s


def _branch(J):
    return np.where(J >= J_MIN, 2, np.where(J >= 0.0, 1, 0))


def _sample_nodes(seed, n=14):
    rng = np.random.default_rng(seed)
    nodes = {(int(rng.integers(1, GRID.ny - 1)), int(rng.integers(1, GRID.nx - 1))) for _ in range(4 * n)}
    nodes |= {(1, 1), (GRID.ny - 2, GRID.nx - 2), (1, GRID.nx - 2)}  # next to every boundary
    return sorted(nodes)[: n + 3]


def _fd(s, params, field, j, i, key, h=H_FD):
    arr = getattr(s, field)
    old = arr[j, i]
    arr[j, i] = old + h
    ep = discrete_energies(s, params, GRID)[key]
    arr[j, i] = old - h
    em = discrete_energies(s, params, GRID)[key]
    arr[j, i] = old
    return (ep - em) / (2 * h)


def _crosses_branch(s, j, i, h=H_FD):
    """True if perturbing u at node (j, i) by ±h moves an adjacent element across J_min or 0."""
    def branches():
        Fxx, Fxy, Fyx, Fyy = element_F(s.ux, s.uy, GRID.spacing)
        J = (Fxx * Fyy - Fxy * Fyx)[max(j - 1, 0): j + 1, max(i - 1, 0): i + 1]
        return _branch(J)

    b0 = branches()
    for field in ("ux", "uy"):
        arr = getattr(s, field)
        for d in (h, -h):
            arr[j, i] += d
            changed = np.any(branches() != b0)
            arr[j, i] -= d
            if changed:
                return True
    return False


def _assert_close(a, b, scale, rtol, what):
    err = np.abs(np.asarray(a) - np.asarray(b)) / scale
    assert err.max() < rtol, f"{what}: max relative error {err.max():.3g}"


CASES = [(e, d) for e in ENERGIES for d in DEGRADATIONS]


@pytest.mark.parametrize("energy,degradation", CASES)
@pytest.mark.parametrize("regime", ["moderate", "large"])
def test_divergence_is_minus_strain_energy_gradient(energy, degradation, regime):
    """∇·(g_e P) at interior nodes = −∂U_strain/∂u / Δ²  (relative ~1e-6)."""
    params = ModelParameters(energy=energy, degradation=degradation)
    grad_amp = 0.1 if regime == "moderate" else 0.9  # "large": inverted and J < J_min elements too
    s = _random_state(100 + CASES.index((energy, degradation)), grad_amp=grad_amp)
    h = GRID.spacing
    F = element_F(s.ux, s.uy, h)
    if regime == "large":
        J = F[0] * F[3] - F[1] * F[2]
        assert (J < 0).any() and ((J >= 0) & (J < J_MIN)).any() and (J >= J_MIN).any()
    g = DEGRADATIONS[degradation].fn.py_func(s.phi)[0]
    g_e = corner_mean(g)
    P = stress_on(ENERGIES[energy], F, params.j_min)
    div_x, div_y = divergence(*(g_e * p for p in P), h)
    scale = max(np.abs(div_x).max(), np.abs(div_y).max())
    checked = 0
    for j, i in _sample_nodes(7):
        if _crosses_branch(s, j, i):
            continue
        for field, div in (("ux", div_x), ("uy", div_y)):
            fd = -_fd(s, params, field, j, i, "U_strain") / h**2
            _assert_close(div[j - 1, i - 1], fd, scale, 1e-6, f"(∇·P)_{field[1]} at node {(j, i)}")
        checked += 1
    assert checked >= 10


@pytest.mark.parametrize("energy,degradation", CASES)
def test_phase_field_terms_are_energy_gradients(energy, degradation):
    params = ModelParameters(energy=energy, degradation=degradation)
    s = _random_state(200 + CASES.index((energy, degradation)))
    h = GRID.spacing
    I = (slice(1, -1), slice(1, -1))
    _, dg, _, dw = DEGRADATIONS[degradation].fn.py_func(s.phi[I])
    e_node = node_mean(energy_on(ENERGIES[energy], element_F(s.ux, s.uy, h), params.j_min))
    strain_term = dg * e_node
    lap_term = params.kappa * laplacian(s.phi, h)
    w_term = dw * params.ec * np.ones_like(dg)
    for (j, i) in _sample_nodes(8):
        a, b = j - 1, i - 1
        _assert_close(strain_term[a, b], _fd(s, params, "phi", j, i, "U_strain") / h**2,
                      np.abs(strain_term).max(), 1e-6, f"g' e_node at {(j, i)}")
        _assert_close(lap_term[a, b], -_fd(s, params, "phi", j, i, "U_grad") / h**2,
                      np.abs(lap_term).max(), 1e-6, f"κ∇²φ at {(j, i)}")
        _assert_close(w_term[a, b], _fd(s, params, "phi", j, i, "U_w") / h**2,
                      np.abs(w_term).max(), 1e-6, f"w' e_c at {(j, i)}")


@pytest.mark.parametrize("backend", ["reference", "cpu"])
@pytest.mark.parametrize("energy", list(ENERGIES))
def test_stepper_rates_are_gradients_of_the_lagrangian(backend, energy):
    """One step of a backend, read back against finite differences of T_h and U_h.

    φ: where G = ∂(T_h − U_h)/∂φ/Δ² < 0, φ_{n+1} = φ_n + χ Δt G; where G > 0, φ_{n+1} = φ_n.
    u: f(φ_{n+1}) a_n + (f(φ_{n+1}) − f(φ_n))/Δt v_n = −∂U_strain(u_n, φ_{n+1})/∂u / Δ².
    The dissipation accumulator grows by the exact decrease of T_h + U_h from φ_n to φ_{n+1} (u_n and the
    momentum f v_n frozen).
    """
    params = ModelParameters(energy=energy, degradation="kkl", kinetic="g_delta", g_delta=1e-2)
    dt = 4e-4
    h = GRID.spacing
    s0 = _random_state(300 + list(ENERGIES).index(energy), phi_lo=0.3, v_amp=0.3)
    s = s0.copy()
    make_stepper(backend, params, GRID, dt, Boundaries("fixed", "fixed")).step(s, 1)
    nodes = _sample_nodes(9)

    G_fd = {}
    for j, i in nodes:
        G_fd[(j, i)] = (_fd(s0, params, "phi", j, i, "T") - _fd(s0, params, "phi", j, i, "U")) / h**2
    G_scale = max(abs(v) for v in G_fd.values())
    n_moved = 0
    for (j, i), G in G_fd.items():
        if G < -1e-6 * G_scale:
            rate = (s.phi[j, i] - s0.phi[j, i]) / (params.chi * dt)
            _assert_close(rate, G, G_scale, 1e-6, f"∂tφ/χ at {(j, i)}")
            n_moved += 1
        elif G > 1e-6 * G_scale:
            assert s.phi[j, i] == s0.phi[j, i]
    assert n_moved >= 3  # the sample exercises the unclamped update

    # acceleration a_n, against the strain energy at (u_n, φ_{n+1})
    mid = s0.copy()
    mid.phi[...] = s.phi
    degr, kin = DEGRADATIONS["kkl"].fn.py_func, KINETICS["g_delta"].fn.py_func
    f0 = kin(*degr(s0.phi)[:2], params.g_delta)[0]
    f1 = kin(*degr(s.phi)[:2], params.g_delta)[0]
    force_scale = 0.0
    pairs = []
    for j, i in nodes:
        for comp in ("x", "y"):
            a_n = getattr(s, "a" + comp)[j, i]
            v_n = getattr(s0, "v" + comp)[j, i]
            lhs = f1[j, i] * a_n + (f1[j, i] - f0[j, i]) / dt * v_n
            rhs = -_fd(mid, params, "u" + comp, j, i, "U_strain") / h**2
            pairs.append((lhs, rhs, (j, i, comp)))
            force_scale = max(force_scale, abs(rhs))
    for lhs, rhs, where in pairs:
        _assert_close(lhs, rhs, force_scale, 1e-6, f"f a_n + ḟ v at {where}")

    # dissipation: the decrease of T_h + U_h from φ_n to φ_{n+1} at frozen u_n and frozen momentum f v_n
    # (discrete_energies, evaluated independently of the kernels; fixed boundaries, so every edge whose
    # energy changes touches an interior node) — exactly, not to first order
    after = mid.copy()
    after.vx[...] = s0.vx * f0 / f1
    after.vy[...] = s0.vy * f0 / f1
    e0, e1 = discrete_energies(s0, params, GRID), discrete_energies(after, params, GRID)
    expected = (e0["T"] + e0["U"]) - (e1["T"] + e1["U"])
    assert expected > 0.0
    assert s.dissipated == pytest.approx(expected, rel=1e-10)
    # … which the first-order G Δφ = Σ (Δφ)²Δ²/(χΔt) misses by more than round-off even at this small Δt
    d = s.phi[1:-1, 1:-1] - s0.phi[1:-1, 1:-1]
    assert abs(float(np.sum(d * d)) * h * h / (params.chi * dt) / expected - 1.0) > 1e-3
