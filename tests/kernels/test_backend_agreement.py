"""The fused Numba backend computes the reference scheme (NumPy) to round-off.

Random start exercising every term: φ ∈ (0.3, 1) (the phase field moves, both the
Euler update and the irreversibility clamp act), random u, v and previous acceleration
a_{n−1}, a nonzero Kelvin damping profile, mirror and fixed columns.
"""
from __future__ import annotations

import numpy as np
import pytest

from dynfrac.kernels import FIELDS, Boundaries, Grid, State, make_stepper
from dynfrac.model import DEGRADATIONS, ENERGIES, KINETICS, ModelParameters

GRID = Grid(23, 19, 0.2)
DT = 8e-4
NSTEPS = 100
TOL64 = 1e-12


def _random_state(seed, dtype=np.float64):
    rng = np.random.default_rng(seed)
    shape = GRID.shape
    y = np.arange(GRID.ny)[:, None] * GRID.spacing
    x = np.arange(GRID.nx)[None, :] * GRID.spacing
    s = State.zeros(GRID)
    s.phi[...] = rng.uniform(0.3, 1.0, shape)
    s.ux[...] = 0.02 * y + 0.02 * rng.standard_normal(shape)
    s.uy[...] = 0.12 * y + 0.03 * np.sin(x) + 0.02 * rng.standard_normal(shape)
    s.vx[...] = 0.1 * rng.standard_normal(shape)
    s.vy[...] = 0.1 * rng.standard_normal(shape)
    s.ax[...] = 0.5 * rng.standard_normal(shape)
    s.ay[...] = 0.5 * rng.standard_normal(shape)
    if dtype != np.float64:
        s = State(*(getattr(s, k).astype(dtype) for k in FIELDS))
    return s


def _damping(seed):
    rng = np.random.default_rng(seed + 1000)
    return rng.uniform(0.0, 0.5, GRID.nx) * (np.arange(GRID.nx) % 3 != 0)  # some columns undamped


def _rel_diffs(a: State, b: State):
    out = {}
    for k in FIELDS:
        x, y = getattr(a, k).astype(np.float64), getattr(b, k).astype(np.float64)
        out[k] = float(np.abs(x - y).max() / max(np.abs(y).max(), 1e-300))
    return out


def _run(backend, params, s, bcs, seed, nsteps=NSTEPS, **kw):
    st = make_stepper(backend, params, GRID, DT, bcs, _damping(seed), **kw)
    return st.step(s, nsteps)


# every energy × degradation with the default kinetic, and every other kinetic with the default
# physics. (Each combination is a separate Numba compile of ~10 s CPU, so the product of all
# three registries is not run.)
COMBOS = (
    [(e, d, "g_delta") for e in ENERGIES for d in DEGRADATIONS]
    + [("neo-hookean", "kkl", k) for k in KINETICS if k != "g_delta"]
)
BCS = [Boundaries("mirror", "fixed"), Boundaries("fixed", "mirror")]


@pytest.mark.parametrize("bcs", BCS, ids=lambda b: f"{b.left}-{b.right}")
@pytest.mark.parametrize("energy,degradation,kinetic", COMBOS)
def test_cpu_matches_reference_float64(energy, degradation, kinetic, bcs):
    params = ModelParameters(energy=energy, degradation=degradation, kinetic=kinetic, g_delta=1e-3)
    seed = COMBOS.index((energy, degradation, kinetic))
    s0 = _random_state(seed)
    # f = g has no mass floor, so its dt is refused; φ ≥ 0.3 keeps f ≥ 0.08 over this run
    check = KINETICS[kinetic].floor(params.g_delta) > 0.0
    ref = _run("reference", params, s0.copy(), bcs, seed, check_stability=check)
    cpu = _run("cpu", params, s0.copy(), bcs, seed, check_stability=check)
    assert ref.step == cpu.step == NSTEPS
    # the run exercises the phase field: it moved down somewhere and was clamped somewhere
    assert (ref.phi < s0.phi - 1e-3).any()
    assert ref.dissipated > 0.0
    d = _rel_diffs(cpu, ref)
    # measured: ≤ 1.1e-13 (g_delta, g), ≤ 2.1e-15 (one) over all fields; the dissipation ≤ 9e-16
    assert max(d.values()) <= TOL64, d
    assert cpu.dissipated == pytest.approx(ref.dissipated, rel=TOL64)


# float32: both backends store in float32 (arithmetic in float64 in the reference, mixed in the
# fused kernels); both are compared to the float64 reference after NSTEPS steps.
# Measured max|Δ|/max|x| per field (both backends, both energies, numba 0.68):
#   φ 8.9e-8, u 6.8e-7, v 2.7e-6, a_{n-1} 1.5e-5, dissipated 2.0e-8 (relative).
# The asserted bounds are ~10× those.
F32_BOUND = {"phi": 1e-6, "ux": 6e-6, "uy": 6e-6, "vx": 3e-5, "vy": 3e-5, "ax": 2e-4, "ay": 2e-4}
F32_BOUND_DISSIPATED = 2e-7


@pytest.mark.parametrize("backend,energy", [("reference", e) for e in ENERGIES] + [("cpu", "neo-hookean")])
def test_float32_close_to_float64_reference(backend, energy):
    params = ModelParameters(energy=energy, degradation="kkl", kinetic="g_delta")
    bcs = Boundaries("mirror", "fixed")
    seed = 5
    ref64 = _run("reference", params, _random_state(seed), bcs, seed)
    s32 = _run(backend, params, _random_state(seed, np.float32), bcs, seed)
    assert s32.phi.dtype == np.float32 and s32.ux.dtype == np.float32
    d = _rel_diffs(s32, ref64)
    assert all(d[k] <= F32_BOUND[k] for k in FIELDS), d
    assert s32.dissipated == pytest.approx(ref64.dissipated, rel=F32_BOUND_DISSIPATED)


@pytest.mark.parametrize("bcs", BCS, ids=lambda b: f"{b.left}-{b.right}")
def test_cpu_block_count_is_bitwise_invisible(bcs):
    """Row blocks with one-row halos reproduce the one-block result bit for bit."""
    params = ModelParameters()
    seed = 3
    runs = {}
    for nb in (1, 3, 7):
        runs[nb] = _run("cpu", params, _random_state(seed), bcs, seed, nsteps=50, nblocks=nb)
    for nb in (3, 7):
        for k in FIELDS:
            np.testing.assert_array_equal(getattr(runs[nb], k), getattr(runs[1], k), err_msg=f"{k}, nblocks={nb}")
        # the dissipation is a sum of per-block partial sums: equal up to summation order
        assert runs[nb].dissipated == pytest.approx(runs[1].dissipated, rel=1e-13)


@pytest.mark.parametrize("backend", ["reference", "cpu"])
def test_phase_field_never_overshoots_below_zero(backend):
    """A nearly broken band (φ = 0.02) carrying a huge strain over the right half of the grid: forward Euler
    alone would take φ below 0 in one step (χΔt g′(φ)e ≫ φ), and g(φ < 0) < 0 is a negative stiffness (a
    blow-up seen in a split crack's wake at g_δ = 0.1). On the left half the same band is unstrained, so
    κ∇²φ − w′e_c > 0 there: without the irreversibility clamp it would heal. Asserted of each backend on its
    own, at every node after every step: φ ≥ 0, φ_{n+1} ≤ φ_n, and the band stays at exactly 0 where
    strained, while unstrained band nodes do not move; the state stays finite. The cpu backend must also
    agree with the reference."""
    params = ModelParameters(energy="linear", degradation="kkl", kinetic="g_delta", g_delta=0.1)
    s = State.zeros(GRID)
    j0 = GRID.ny // 2
    half = GRID.nx // 2
    s.phi[...] = 1.0
    s.phi[j0 - 1:j0 + 2, :] = 0.02
    y = (np.arange(GRID.ny)[:, None] - j0) * GRID.spacing * np.ones((1, GRID.nx))
    opening = np.where(y > 0, 2.5, np.where(y < 0, -2.5, 0.0)) + 0.01 * y  # opening 5ξ across 2 cells
    s.uy[:, half:] = opening[:, half:]
    chi_dt = params.chi * DT
    dg = 12 * 0.02**2 - 12 * 0.02**3
    assert chi_dt * dg * 2 * (2.5 / GRID.spacing) ** 2 > 0.02  # the unclamped step would overshoot
    # on the unstrained part the rate is positive: κ∇²φ (band centre: (1 − 0.02)·0 + …) − w′(φ) e_c > 0
    kappa, ec = params.kappa, params.ec
    lap_edge = (1.0 - 0.02) / GRID.spacing ** 2  # band edge rows see one intact neighbour
    assert kappa * lap_edge + dg * ec > 0
    st = s.copy()
    stepper = make_stepper(backend, params, GRID, DT, Boundaries("mirror", "mirror"))
    prev = st.phi.copy()
    for _ in range(3):
        stepper.step(st, 1)
        assert st.phi.min() >= 0.0
        assert (st.phi <= prev).all(), float((st.phi - prev).max())
        prev = st.phi.copy()
    assert st.phi.min() == 0.0 and (st.phi[j0, half + 2:-1] == 0.0).all()
    assert (st.phi[j0 - 1:j0 + 2, 1:half - 3] == 0.02).all()  # no healing on the unstrained band
    assert st.is_finite()
    if backend != "reference":
        ref = s.copy()
        make_stepper("reference", params, GRID, DT, Boundaries("mirror", "mirror")).step(ref, 3)
        for k in FIELDS:
            a, b = getattr(st, k), getattr(ref, k)
            assert np.max(np.abs(a - b)) <= TOL64 * max(1.0, np.max(np.abs(b))), k


@pytest.mark.parametrize("band", [False, True], ids=["damaged-everywhere", "band"])
@pytest.mark.parametrize("energy,degradation", [("neo-hookean", "kkl"), ("linear", "modified")])
def test_cpu_matches_reference_with_phi_substeps(energy, degradation, band):
    """3 φ sub-steps per step at Δt = 5e-3 (1.8 × the single-step diffusion limit): the same rows are
    sub-stepped (all interior rows, or the band around damaged rows 5–11 of 19 with intact rows
    outside), and fields and booked dissipation agree to round-off."""
    params = ModelParameters(energy=energy, degradation=degradation, g_delta=1e-3)
    s0 = _random_state(7)
    if band:
        s0.phi[:5] = 1.0
        s0.phi[12:] = 1.0
    bcs = Boundaries("mirror", "fixed")
    st_ref = make_stepper("reference", params, GRID, 5e-3, bcs, _damping(7), phi_substeps=3)
    st_cpu = make_stepper("cpu", params, GRID, 5e-3, bcs, _damping(7), phi_substeps=3)
    ref, cpu = st_ref.step(s0.copy(), 40), st_cpu.step(s0.copy(), 40)
    d = _rel_diffs(ref, cpu)
    assert max(d.values()) <= TOL64, d
    assert abs(ref.dissipated - cpu.dissipated) <= TOL64 * abs(ref.dissipated)
    assert (ref.phi < s0.phi - 1e-3).any()
    if band:  # at the start only rows 4–12 are sub-stepped; the others take one long step
        from dynfrac.kernels.reference import phi_band

        assert phi_band(s0.phi) == (4, 13)


@pytest.mark.parametrize("k", [2, 5])
def test_cpu_substeps_in_the_sweep_match_reference_for_any_blocks(k):
    """The cpu sweep takes the band's k φ sub-steps itself, L = k − 1 rows behind its element rows, each
    block starting up to L rows early where the band crosses its lower edge. Whatever the blocks (1, or
    3 and 5, whose edges fall inside the band, some within L rows of its ends), the fields agree with the
    reference's separate sub-steps to round-off and are bitwise the same for every block count."""
    params = ModelParameters(energy="linear", degradation="modified", g_delta=1e-2)
    s0 = _random_state(11)
    s0.phi[:6] = 1.0
    s0.phi[15:] = 1.0  # the band: rows 5–15 at the start, wider as φ falls
    bcs = Boundaries("mirror", "mirror")
    dt = 2.2e-3 * k  # k sub-steps of 2.2e-3 (0.8 × the one-step diffusion limit 2.8e-3)
    ref = make_stepper("reference", params, GRID, dt, bcs, _damping(11), phi_substeps=k).step(s0.copy(), 25)
    outs = [make_stepper("cpu", params, GRID, dt, bcs, _damping(11), phi_substeps=k, nblocks=nb).step(s0.copy(), 25)
            for nb in (1, 3, 5)]
    for cpu in outs:
        d = _rel_diffs(ref, cpu)
        assert max(d.values()) <= TOL64, d
        assert abs(ref.dissipated - cpu.dissipated) <= TOL64 * abs(ref.dissipated)
    for cpu in outs[1:]:
        for f in FIELDS:
            assert np.array_equal(getattr(cpu, f), getattr(outs[0], f)), f
        assert cpu.dissipated == outs[0].dissipated
    assert (ref.phi < s0.phi - 1e-3).any()
