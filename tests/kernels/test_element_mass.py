"""The element-consistent mass (``model.mass = "element"``): f_n = f(ḡ_n), ḡ_n the mean g_e of node n's four
elements.

What is asserted, and why it would fail if the physics were wrong:
- the mass factor on hand-computed configurations (a single broken node in intact material) and the total
  mass it conserves (the weights of each node's g sum to 1 over the nodes it feeds);
- the φ drive is the φ-gradient of the kinetic energy T = ½ Σ_n f_n |v_n|² Δ² (finite differences of T);
- the energy identity T + U + dissipated conserved to first order in Δt with moving nodes, a damaged spot and
  φ sub-steps (the mass rate, the drive and the booking must all be the element mass's for it to hold);
- the cpu backend's passes compute the reference scheme to round-off, float64 and float32, bitwise the same
  for any thread count;
- the element mass runs at g_δ = 1e-4 where the nodal mass is refused (the vanishing-mass crack).
"""
from __future__ import annotations

import numba
import numpy as np
import pytest

from dynfrac.kernels import FIELDS, Boundaries, Grid, State, make_stepper
from dynfrac.kernels.observe import observed_energies
from dynfrac.kernels.operators import discrete_energies, mass_factor
from dynfrac.kernels.reference import ReferenceStepper
from dynfrac.model import ModelParameters, ParameterError

from tests.kernels.test_backend_agreement import BCS, GRID as AGRID, _damping, _random_state, _rel_diffs
from tests.kernels.test_energy_identity import FIXED, GRID as EGRID, _damaged_strained_block, _smooth

TOL64 = 1e-12


def _params(**kw):
    kw.setdefault("g_delta", 1e-3)
    return ModelParameters(mass="element", **kw)


# -- the mass factor ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("g_delta", [1e-4, 1e-2])
def test_single_broken_node_mass_by_hand(g_delta):
    """φ = 0 at one node of intact material: its ḡ is 1 − 4/16 (its own weight), an edge neighbour's 1 − 2/16,
    a corner neighbour's 1 − 1/16; with the nodal mass the broken node alone has f = g_δ/(1 + g_δ)."""
    phi = np.ones((9, 9))
    phi[4, 4] = 0.0
    for name in ("kkl", "modified"):
        p = ModelParameters(mass="element", degradation=name, g_delta=g_delta)
        f = mass_factor(phi, p)
        k = lambda gbar: (gbar + g_delta) / (1.0 + g_delta)  # noqa: E731
        assert f[4, 4] == pytest.approx(k(12 / 16), rel=1e-14)
        for j, i in ((3, 4), (5, 4), (4, 3), (4, 5)):
            assert f[j, i] == pytest.approx(k(14 / 16), rel=1e-14)
        for j, i in ((3, 3), (3, 5), (5, 3), (5, 5)):
            assert f[j, i] == pytest.approx(k(15 / 16), rel=1e-14)
        others = np.ones_like(f, dtype=bool)
        others[3:6, 3:6] = False
        np.testing.assert_allclose(f[others], 1.0, rtol=1e-14)
        fn = mass_factor(phi, ModelParameters(degradation=name, g_delta=max(g_delta, 1e-3)))
        assert fn[4, 4] == pytest.approx(max(g_delta, 1e-3) / (1.0 + max(g_delta, 1e-3)))


def test_element_mass_redistributes_without_changing_the_total():
    """Away from the boundary every node's g feeds the nodes around it with weights summing to 1, so Σ f_n over
    a region holding all the damage is the same for both masses (here a random damaged patch in intact rows)."""
    rng = np.random.default_rng(0)
    phi = np.ones((30, 40))
    phi[8:22, 10:30] = rng.uniform(0.0, 1.0, (14, 20))
    pe, pn = _params(), ModelParameters(g_delta=1e-3)
    fe, fn = mass_factor(phi, pe), mass_factor(phi, pn)
    assert np.sum(fe) == pytest.approx(np.sum(fn), rel=1e-13)
    assert np.abs(fe - fn).max() > 0.05  # and it does redistribute


# -- the φ drive is ∂T/∂φ ---------------------------------------------------------------------------------------

def test_phi_drive_is_the_gradient_of_the_kinetic_energy():
    """½ f′(φ_a) · (phi_drive_v2)_a = ∂T/∂φ_a for T = ½ Σ_n f_n |v_n|² (per unit area), by central finite
    differences at 12 interior nodes of a random state (the nodal drive, a node's own |v|², fails this)."""
    p = _params(g_delta=1e-2)
    s = _random_state(7)
    st = ReferenceStepper(p, AGRID, 8e-4, check_stability=False)
    I = (slice(1, -1), slice(1, -1))

    def T(phi):
        return 0.5 * float(np.sum(st.node_f(phi) * (s.vx[I] ** 2 + s.vy[I] ** 2)))

    v2 = st.phi_drive_v2(s.vx, s.vy)
    g, dg, _, _ = st.degr(s.phi[I])
    _, df = st.kin(g, dg, p.g_delta)
    drive = 0.5 * df * v2
    rng = np.random.default_rng(1)
    eps = 1e-6
    for _ in range(12):
        j, i = int(rng.integers(1, AGRID.ny - 1)), int(rng.integers(1, AGRID.nx - 1))
        up, dn = s.phi.copy(), s.phi.copy()
        up[j, i] += eps
        dn[j, i] -= eps
        fd = (T(up) - T(dn)) / (2 * eps)
        assert drive[j - 1, i - 1] == pytest.approx(fd, rel=1e-6, abs=1e-9), (j, i)


# -- the energy identity ------------------------------------------------------------------------------------------

def _moving_damaged_block(params):
    s = _damaged_strained_block(params)
    s.vx[...] = _smooth(11, 0.3)
    s.vy[...] = _smooth(12, 0.3)
    return s


def _ledger(params, s0, dt, t_end, sample, phi_substeps=1):
    s = s0.copy()
    st = make_stepper("cpu", params, EGRID, dt, FIXED, check_stability=False, phi_substeps=phi_substeps)
    e0 = discrete_energies(s, params, EGRID)
    E0 = e0["T"] + e0["U"]
    worst = 0.0
    for _ in range(int(round(t_end / sample))):
        st.step(s, int(round(sample / dt)))
        assert s.is_finite()
        e = discrete_energies(s, params, EGRID)
        worst = max(worst, abs(e["T"] + e["U"] + s.dissipated - E0))
    return worst, s, E0


@pytest.mark.parametrize("phi_substeps", [1, 4])
def test_energy_identity_first_order_with_element_mass(phi_substeps):
    """T + U + dissipated (T with the element mass, booked by the element mass) drifts at first order in Δt while
    the spot breaks under moving nodes; measured ratios on halving Δt 1.9–2.1."""
    params = _params(g_delta=1e-3)
    s0 = _moving_damaged_block(params)
    dts = (1.6e-3, 8e-4, 4e-4) if phi_substeps == 1 else (3.2e-3, 1.6e-3, 8e-4)
    res = [_ledger(params, s0, dt, 0.4, 0.05, phi_substeps) for dt in dts]
    drifts = [r[0] for r in res]
    final, E0 = res[-1][1], res[-1][2]
    assert final.dissipated > 0.01 * E0
    assert final.phi.mean() < s0.phi.mean() - 0.01, (final.phi.mean(), s0.phi.mean())  # the spot grew
    print(drifts)
    for coarse, fine in zip(drifts, drifts[1:]):
        assert 1.7 <= coarse / fine <= 2.4, drifts
    e = discrete_energies(final, params, EGRID)
    assert abs(e["T"] + e["U"] - E0) > 20 * drifts[-1]


def test_energy_identity_fails_with_the_nodal_kinetic_energy():
    """The same books kept with the nodal T (the element run's states, nodal f in T): off by far more than the
    drift — the identity above is the element mass's, not one any T would pass."""
    params = _params(g_delta=1e-3)
    s0 = _moving_damaged_block(params)
    worst, final, E0 = _ledger(params, s0, 4e-4, 0.4, 0.05)
    nodal = ModelParameters(g_delta=1e-3)
    e0, e = discrete_energies(s0, nodal, EGRID), discrete_energies(final, nodal, EGRID)
    wrong = abs(e["T"] + e["U"] + final.dissipated - e0["T"] - e0["U"])
    assert wrong > 10 * worst, (wrong, worst)


# -- the cpu backend against the reference ------------------------------------------------------------------------

def _band_state(seed):
    s = _random_state(seed)
    s.phi[...] = 1.0
    s.phi[8:11, 3:20] = np.random.default_rng(seed).uniform(0.2, 0.99, (3, 17))
    return s


@pytest.mark.parametrize("bcs", BCS, ids=lambda b: f"{b.left}-{b.right}")
@pytest.mark.parametrize("case", ["random", "band-substeps"])
@pytest.mark.parametrize("energy,degradation", [("neo-hookean", "kkl"), ("linear", "modified")])
def test_cpu_element_mass_matches_reference(energy, degradation, case, bcs):
    params = _params(energy=energy, degradation=degradation, g_delta=1e-4)
    sub = 1 if case == "random" else 3
    s0 = _random_state(2) if case == "random" else _band_state(2)
    dt = 8e-4 * sub
    ref = make_stepper("reference", params, AGRID, dt, bcs, _damping(2), phi_substeps=sub).step(s0.copy(), 100)
    cpu_st = make_stepper("cpu", params, AGRID, dt, bcs, _damping(2), phi_substeps=sub)
    assert type(cpu_st).__name__ == "CpuElementStepper"
    cpu = cpu_st.step(s0.copy(), 100)
    assert (ref.phi < s0.phi - 1e-3).any() and ref.dissipated > 0.0
    d = _rel_diffs(cpu, ref)
    assert max(d.values()) <= TOL64, d  # measured ≤ 4.1e-14
    assert cpu.dissipated == pytest.approx(ref.dissipated, rel=TOL64)
    # and the element mass is not the nodal one on the same state
    nodal = make_stepper("reference", ModelParameters(energy=energy, degradation=degradation, g_delta=1e-3), AGRID,
                         dt, bcs, _damping(2), phi_substeps=sub).step(s0.copy(), 100)
    assert max(_rel_diffs(nodal, ref).values()) > 1e-4


def test_cpu_element_mass_float32_close_to_float64_reference():
    params = _params()
    bcs = BCS[0]
    ref64 = make_stepper("reference", params, AGRID, 8e-4, bcs, _damping(5)).step(_random_state(5), 100)
    s32 = make_stepper("cpu", params, AGRID, 8e-4, bcs, _damping(5)).step(_random_state(5, np.float32), 100)
    assert s32.phi.dtype == np.float32
    d = _rel_diffs(s32, ref64)
    bound = {"phi": 1e-6, "ux": 6e-6, "uy": 6e-6, "vx": 3e-5, "vy": 3e-5, "ax": 2e-4, "ay": 2e-4}
    assert all(d[k] <= bound[k] for k in FIELDS), d


def test_cpu_element_mass_bitwise_for_any_thread_count():
    params = _params()
    out = {}
    n0 = numba.get_num_threads()
    try:
        for t in sorted({1, n0}):
            numba.set_num_threads(t)
            out[t] = make_stepper("cpu", params, AGRID, 2.4e-3, BCS[1], _damping(3), phi_substeps=3).step(
                _band_state(3), 40)
    finally:
        numba.set_num_threads(n0)
    a, b = out[min(out)], out[max(out)]
    for k in FIELDS:
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert a.dissipated == b.dissipated


def test_observed_energies_use_the_element_mass():
    params = _params()
    s = _random_state(4)
    o, d = observed_energies(s, params, AGRID, _damping(4)), discrete_energies(s, params, AGRID)
    assert o["T"] == pytest.approx(d["T"], rel=1e-13)
    assert o["T"] != pytest.approx(discrete_energies(s, ModelParameters(g_delta=1e-3), AGRID)["T"], rel=1e-6)


# -- what runs ------------------------------------------------------------------------------------------------------

def test_g_delta_floor_depends_on_the_mass():
    assert ModelParameters(mass="element", g_delta=1e-4).g_delta == 1e-4
    with pytest.raises(ParameterError, match="model.g_delta.*≥ 0.001.*nodal"):
        ModelParameters(g_delta=1e-4)
    with pytest.raises(ParameterError, match="model.g_delta.*≥ 0.0001.*element"):
        ModelParameters(mass="element", g_delta=5e-5)
    with pytest.raises(ParameterError, match="model.mass"):
        ModelParameters(mass="element", kinetic="g")


def test_cpu_element_mass_split_into_calls_and_steppers_is_bitwise():
    """40 steps in one call equal 15 + 25 steps by two separate steppers (what a resume does): the element
    passes keep nothing between steps."""
    params = _params()
    s_a = make_stepper("cpu", params, AGRID, 2.4e-3, BCS[0], _damping(6), phi_substeps=3).step(_band_state(6), 40)
    s_b = _band_state(6)
    make_stepper("cpu", params, AGRID, 2.4e-3, BCS[0], _damping(6), phi_substeps=3).step(s_b, 15)
    make_stepper("cpu", params, AGRID, 2.4e-3, BCS[0], _damping(6), phi_substeps=3).step(s_b, 25)
    for k in FIELDS:
        np.testing.assert_array_equal(getattr(s_a, k), getattr(s_b, k), err_msg=k)
    assert s_a.step == s_b.step == 40
