"""The cpu sweep's intact-row path (``cpu_kernels._intact_phi_row``) changes no bit.

Where φ = 1 on a node row and both its neighbours, the sweep writes the constants of φ = 1 instead of
evaluating the degradation per node, and keeps φ = 1 when its rate cannot be negative there. The state
here is a strip with a crack band (φ random in (0, 1)) between intact rows, strained so that the
modified set's intact rows near a hot spot exceed e_c/4 (their φ must fall: the path is refused there).
Each case runs with the path on and off (bitwise equal), against the NumPy reference (round-off), and
checks that the path was taken on most rows.
"""
from __future__ import annotations

import numpy as np
import pytest

from dynfrac.kernels import FIELDS, Boundaries, Grid, State, make_stepper
from dynfrac.model import ModelParameters

GRID = Grid(41, 61, 0.2)
DT = 8e-4
NSTEPS = 40
BAND = slice(25, 36)  # the crack band's node rows
HOT = (8, slice(28, 32))  # node row and columns of the hot spot: intact φ, e > e_c/4 on its elements


def _strip_state(seed: int, hot: float, dtype=np.float64) -> State:
    rng = np.random.default_rng(seed)
    ny, nx = GRID.ny, GRID.nx
    y = np.arange(ny)[:, None] * GRID.spacing
    s = State.zeros(GRID)
    s.phi[...] = 1.0
    # a damaged band: φ dips smoothly to 0.1 on its middle row (±0.05 noise), exactly 1 outside it
    yb = (np.arange(BAND.start, BAND.stop) - (BAND.start + BAND.stop - 1) / 2) * GRID.spacing
    prof = 1.0 - 0.9 * np.exp(-0.5 * (yb / 0.4) ** 2)
    s.phi[BAND, : nx // 2] = np.clip(prof[:, None] + 0.05 * rng.uniform(-1, 1, (yb.size, nx // 2)), 0.0, 1.0)
    s.ux[...] = 1e-3 * rng.standard_normal((ny, nx))
    s.uy[...] = 0.02 * y + 1e-3 * rng.standard_normal((ny, nx))
    s.vx[...] = 0.05 * rng.standard_normal((ny, nx))
    s.vy[...] = 0.05 * rng.standard_normal((ny, nx))
    s.ax[...] = 0.2 * rng.standard_normal((ny, nx))
    s.ay[...] = 0.2 * rng.standard_normal((ny, nx))
    r, cols = HOT
    s.uy[r, cols] += hot  # a bump on node row r: large e on element rows r − 1 and r (and their ends)
    if dtype != np.float64:
        s = State(*(getattr(s, k).astype(dtype) for k in FIELDS))
    return s


def _run(backend, params, s, k_sub=1, **kw):
    damping = np.zeros(GRID.nx)
    damping[-6:] = 0.3
    st = make_stepper(backend, params, GRID, DT, Boundaries("mirror", "fixed"), damping, phi_substeps=k_sub, **kw)
    st.step(s, NSTEPS)
    return s, st


CASES = [("linear", "modified", 1), ("linear", "modified", 3), ("neo-hookean", "kkl", 1),
         ("neo-hookean", "kkl", 3), ("neo-hookean", "modified", 1)]


@pytest.mark.parametrize("energy,degradation,k_sub", CASES)
def test_intact_rows_are_bitwise_the_full_evaluation(energy, degradation, k_sub):
    params = ModelParameters(energy=energy, degradation=degradation, g_delta=1e-2)
    s0 = _strip_state(3, hot=0.06)
    fast, st = _run("cpu", params, s0.copy(), k_sub)
    full, st_full = _run("cpu", params, s0.copy(), k_sub, intact_rows=False)
    ref, _ = _run("reference", params, s0.copy(), k_sub)
    for k in FIELDS:
        assert np.array_equal(getattr(fast, k), getattr(full, k)), k
        a, b = getattr(fast, k), getattr(ref, k)
        assert np.abs(a - b).max() <= 1e-12 * max(np.abs(b).max(), 1e-300), k
    assert fast.dissipated == full.dissipated
    assert abs(fast.dissipated - ref.dissipated) <= 1e-12 * abs(ref.dissipated)
    # the path was taken on the intact rows away from the band and the hot spot. (KKL without sub-steps:
    # the band's φ deficit diffuses outwards row by row — KKL's g′(1) = 0 gives it no threshold — so after
    # 40 steps only a few rows are still exactly 1; with sub-steps the rows off the band take no κ∇²φ.)
    few = degradation == "kkl" and k_sub == 1
    assert st.intact_rows_taken >= (4 if few else (GRID.ny - 2) // 3), st.intact_rows_taken
    assert st_full.intact_rows_taken == 0
    # the band's φ moved; so did the modified set's φ at the intact hot spot (e > e_c/4 there)
    assert (ref.phi[BAND] < s0.phi[BAND] - 1e-3).any()
    r, cols = HOT
    hot_fell = (ref.phi[r - 1:r + 3, cols] < 1.0).any()
    if degradation == "modified":
        assert hot_fell
    elif not few:
        assert not hot_fell  # KKL: e there is below e_c


def test_intact_rows_float32_bitwise():
    params = ModelParameters(energy="neo-hookean", degradation="modified", g_delta=1e-2)
    s0 = _strip_state(5, hot=0.06, dtype=np.float32)
    fast, st = _run("cpu", params, s0.copy(), 3)
    full, _ = _run("cpu", params, s0.copy(), 3, intact_rows=False)
    for k in FIELDS:
        assert np.array_equal(getattr(fast, k), getattr(full, k)), k
    assert fast.dissipated == full.dissipated
    assert st.intact_rows_taken > 0
