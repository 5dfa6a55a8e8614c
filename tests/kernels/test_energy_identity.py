"""Energy balance of the time-stepping: d(T + U)/dt = −2D, and irreversibility.

All-fixed boundaries (Boundaries('fixed', 'fixed')), no damping; energies from
``kernels.operators.discrete_energies``, the functional whose gradient the scheme is.

(a) φ held fixed: T + U is conserved up to the Beeman integration error. Measured (25 × 21
    grid, t ∈ [0, 1], drift = max over t of |E(t) − E(0)| sampled every 0.04):
    halving dt divides the drift by 3.86–3.95 (dt = 0.01 → 0.005 → 0.0025) for both energies,
    i.e. O(dt²). (The end-point value alone oscillates in sign at coarse dt, so the
    maximum over the interval is used.)
(b) φ evolving (a uniformly strained block with a damaged spot, e > e_c so the spot
    grows): E = T + U + dissipated is conserved to first order (forward Euler for φ).
    Measured drift ratio on halving dt = 1.97–2.05 for dt = 1.6e-3 … 1e-4, all three
    physics combinations below.
(c) φ never increases, checked after every single step.
"""
from __future__ import annotations

import numpy as np
import pytest

from dynfrac.kernels import Boundaries, Grid, State, make_stepper
from dynfrac.kernels.pointwise import energy_on, stress_on
from dynfrac.kernels.operators import (
    corner_mean,
    discrete_energies,
    divergence,
    element_F,
    laplacian,
    node_mean,
)
from dynfrac.model import DEGRADATIONS, ENERGIES, KINETICS, ModelParameters

GRID = Grid(25, 21, 0.2)
FIXED = Boundaries("fixed", "fixed")


def _smooth(seed, amp):
    """Sum of the nine lowest sine modes vanishing on the boundary."""
    rng = np.random.default_rng(seed)
    X = np.arange(GRID.nx)[None, :] / (GRID.nx - 1)
    Y = np.arange(GRID.ny)[:, None] / (GRID.ny - 1)
    out = np.zeros(GRID.shape)
    for m in range(1, 4):
        for n in range(1, 4):
            out += rng.standard_normal() * np.sin(m * np.pi * X) * np.sin(n * np.pi * Y) / (m * n)
    return amp * out


def _f(params, phi):
    g, dg, _, _ = DEGRADATIONS[params.degradation].fn.py_func(phi)
    return KINETICS[params.kinetic].fn.py_func(g, dg, params.g_delta)[0] * np.ones_like(phi)


def _set_consistent_acceleration(s, params):
    """a_{−1} := ∇·P(u_0, φ_0)/f(φ_0), so that the first step is as accurate as the rest."""
    h = GRID.spacing
    P = stress_on(ENERGIES[params.energy], element_F(s.ux, s.uy, h), params.j_min)
    g = DEGRADATIONS[params.degradation].fn.py_func(s.phi)[0]
    dx, dy = divergence(*(corner_mean(g) * p for p in P), h)
    f = _f(params, s.phi)[1:-1, 1:-1]
    s.ax[1:-1, 1:-1] = dx / f
    s.ay[1:-1, 1:-1] = dy / f


def _energy(s, params):
    d = discrete_energies(s, params, GRID)
    return d["T"] + d["U"]


def _drift(params, s0, dt, t_end, sample, include_dissipation, check=None, phi_substeps=1):
    s = s0.copy()
    st = make_stepper("cpu", params, GRID, dt, FIXED, check_stability=False, phi_substeps=phi_substeps)
    E0 = _energy(s, params) + s.dissipated
    k = int(round(sample / dt))
    worst = 0.0
    for _ in range(int(round(t_end / sample))):
        st.step(s, k)
        assert s.is_finite()
        if check is not None:
            check(s)
        E = _energy(s, params) + (s.dissipated if include_dissipation else 0.0)
        worst = max(worst, abs(E - E0))
    return worst, s


# -- (a) φ fixed: second order ---------------------------------------------------------

A_CASES = [
    # KKL: g'(1) = w'(1) = f'(1) = 0, so φ ≡ 1 is exactly stationary.
    ("neo-hookean", "kkl", 0.1),
    ("linear", "kkl", 0.1),
    # modified: G(φ = 1) = −4 e + e_c + 2|v|²/(1+g_δ) > 0 while e < e_c/4, so the clamp
    # holds φ ≡ 1; the small amplitude keeps e < 0.025 everywhere (checked every sample).
    ("neo-hookean", "modified", 0.03),
]


@pytest.mark.parametrize("energy,degradation,amp", A_CASES)
def test_energy_drift_second_order_with_phase_field_fixed(energy, degradation, amp):
    params = ModelParameters(energy=energy, degradation=degradation)
    s0 = State.zeros(GRID)
    for k, name in enumerate(("ux", "uy", "vx", "vy")):
        getattr(s0, name)[...] = _smooth(k + 1, amp)
    _set_consistent_acceleration(s0, params)

    def phi_fixed(s):
        assert np.all(s.phi == 1.0)

    drifts = [
        _drift(params, s0, dt, t_end=1.0, sample=0.04, include_dissipation=False, check=phi_fixed)[0]
        for dt in (0.01, 0.005, 0.0025)
    ]
    E0 = _energy(s0, params)
    assert drifts[-1] < 1e-4 * E0  # and the drift is small in absolute terms
    for coarse, fine in zip(drifts, drifts[1:]):
        assert 3.0 <= coarse / fine <= 5.0, drifts


# -- (b) φ evolving: first order -----------------------------------------------------------

B_CASES = [("neo-hookean", "kkl"), ("linear", "kkl"), ("neo-hookean", "modified")]


def _damaged_strained_block(params, strain=0.3):
    """u_y = ε y (e(ε = 0.3) ≈ 0.14–0.18 > e_c = 0.1) and a damaged spot φ = 1 − 0.6 e^{−r²}."""
    s = State.zeros(GRID)
    y = np.arange(GRID.ny)[:, None] * GRID.spacing
    x = np.arange(GRID.nx)[None, :] * GRID.spacing
    s.uy[...] = strain * y + 0.0 * x
    r2 = (x - x.mean()) ** 2 + (y - y.mean()) ** 2
    s.phi[...] = 1.0 - 0.6 * np.exp(-r2)
    _set_consistent_acceleration(s, params)
    return s


@pytest.mark.parametrize("energy,degradation", B_CASES)
def test_energy_with_dissipation_conserved_to_first_order(energy, degradation):
    params = ModelParameters(energy=energy, degradation=degradation)
    s0 = _damaged_strained_block(params)
    results = [_drift(params, s0, dt, t_end=0.5, sample=0.05, include_dissipation=True) for dt in (8e-4, 4e-4, 2e-4)]
    drifts = [r[0] for r in results]
    final = results[-1][1]
    # the phase field really evolved: energy was dissipated and the spot deepened
    assert final.dissipated > 0.01 * _energy(s0, params)  # measured 0.03–0.27 of E(0)
    assert final.phi.mean() < s0.phi.mean() - 0.01
    # measured ratio 1.97–2.05: first order in dt
    for coarse, fine in zip(drifts, drifts[1:]):
        assert 1.7 <= coarse / fine <= 2.4, drifts
    # and without the dissipation term the balance fails by much more than the drift
    E_end = _energy(final, params)
    assert abs(E_end - _energy(s0, params)) > 20 * drifts[-1]


@pytest.mark.parametrize("energy,degradation", [("neo-hookean", "kkl"), ("linear", "modified")])
def test_energy_with_phi_substeps_conserved_to_first_order(energy, degradation):
    """4 φ sub-steps per step at Δt = 3.2e-3 … 8e-4 (the first beyond the single-step diffusion limit
    βΔ²/4 = 2.8e-3): T + U + dissipated (booked exactly, once per step) still drifts at first
    order (measured ratios 2.11, 2.00 and 2.03, 2.01), and by the same amount as one step of Δt/4 would
    (ratio to the single-step drift at equal Δt/k: 1.0–1.6)."""
    params = ModelParameters(energy=energy, degradation=degradation)
    s0 = _damaged_strained_block(params)
    res = [_drift(params, s0, dt, t_end=0.5, sample=0.05, include_dissipation=True, phi_substeps=4)
           for dt in (3.2e-3, 1.6e-3, 8e-4)]
    drifts = [r[0] for r in res]
    for coarse, fine in zip(drifts, drifts[1:]):
        assert 1.7 <= coarse / fine <= 2.4, drifts
    final = res[-1][1]
    assert final.dissipated > 0.01 * _energy(s0, params)
    assert abs(_energy(final, params) - _energy(s0, params)) > 20 * drifts[-1]


@pytest.mark.parametrize("energy,degradation", [("neo-hookean", "kkl"), ("linear", "modified")])
def test_dissipation_booked_exactly_at_large_substeps(energy, degradation):
    """3 φ sub-steps at 0.8× the diffusion limit each (Δt = 6.7e-3, as ``time.dt = "auto"`` takes them): the
    books T + U + dissipated close to 0.1 % of the dissipated energy over t = 0.2 (measured 0.10 % and 0.07 %),
    as they do at Δt = 8e-4 with one step (0.01 %). The first-order booking h² Σ G Δφ per sub-step, which this
    replaced, left 0.81 % and 5.2 % (the second-order term ½Δφ·∂²U/∂φ²·Δφ is not small at such sub-steps)."""
    params = ModelParameters(energy=energy, degradation=degradation)
    s0 = _damaged_strained_block(params)
    s = s0.copy()
    make_stepper("cpu", params, GRID, 6.7e-3, FIXED, check_stability=False, phi_substeps=3).step(s, 30)
    assert s.is_finite()
    released = _energy(s0, params) - _energy(s, params)
    assert s.dissipated > 0.01 * _energy(s0, params)
    assert abs(released - s.dissipated) < 3e-3 * s.dissipated, (released, s.dissipated)


# -- (c) irreversibility -----------------------------------------------------------------------


def _rate_G(s, params):
    """The unclamped φ rate G (interior nodes), assembled from the reference pieces."""
    h = GRID.spacing
    I = (slice(1, -1), slice(1, -1))
    g, dg, _, dw = DEGRADATIONS[params.degradation].fn.py_func(s.phi[I])
    _, df = KINETICS[params.kinetic].fn.py_func(g, dg, params.g_delta)
    e_node = node_mean(energy_on(ENERGIES[params.energy], element_F(s.ux, s.uy, h), params.j_min))
    return (params.kappa * laplacian(s.phi, h) - dg * e_node - dw * params.ec
            + 0.5 * df * (s.vx[I] ** 2 + s.vy[I] ** 2))


@pytest.mark.parametrize("backend", ["cpu", "reference"])
@pytest.mark.parametrize("bcs", [FIXED, Boundaries("mirror", "mirror")], ids=["fixed", "mirror"])
def test_phase_field_never_increases(backend, bcs):
    params = ModelParameters()
    rng = np.random.default_rng(42)
    s = State.zeros(GRID)
    s.phi[...] = rng.uniform(0.2, 1.0, GRID.shape)
    y = np.arange(GRID.ny)[:, None] * GRID.spacing
    s.uy[...] = 0.2 * y + 0.02 * rng.standard_normal(GRID.shape)
    s.ux[...] = 0.02 * rng.standard_normal(GRID.shape)
    s.vx[...] = 0.3 * rng.standard_normal(GRID.shape)
    s.vy[...] = 0.3 * rng.standard_normal(GRID.shape)
    if bcs.left == "mirror":  # a mirror column starts as a copy of its neighbour (else step 1 overwrites it)
        for k in ("phi", "ux", "uy", "vx", "vy"):
            a = getattr(s, k)
            a[1:-1, 0], a[1:-1, -1] = a[1:-1, 1], a[1:-1, -2]
    st = make_stepper(backend, params, GRID, 8e-4, bcs)
    phi_init = s.phi.copy()
    n_would_heal = 0
    for _ in range(150):
        G = _rate_G(s, params)
        n_would_heal += int((G > 0).sum())  # the clamp has work to do
        before = s.phi.copy()
        st.step(s, 1)
        assert np.all(s.phi <= before), "φ increased"
    assert n_would_heal > 1000
    assert (s.phi < phi_init - 1e-2).sum() > 50  # and φ decreased elsewhere
