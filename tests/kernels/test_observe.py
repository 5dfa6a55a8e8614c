"""The run's compiled observation (``kernels.observe.observed_energies``) against the definitions it replaces:
``operators.discrete_energies`` (the energies whose gradient the scheme is) and ``budget.damping_power``, on a
random state for every energy, degradation and kinetic degradation, in float64 and float32, and for any
thread count."""
import numba
import numpy as np
import pytest

from dynfrac.diagnostics.budget import damping_power
from dynfrac.kernels import Grid, State
from dynfrac.kernels.observe import observed_energies
from dynfrac.kernels.operators import discrete_energies
from dynfrac.model import ModelParameters


def _random_state(grid, dtype, seed=3):
    rng = np.random.default_rng(seed)
    s = State.zeros(grid, dtype=dtype)
    shape = s.phi.shape
    s.phi[...] = rng.uniform(0.0, 1.0, shape)
    s.ux[...] = rng.normal(0.0, 0.05, shape)
    s.uy[...] = rng.normal(0.0, 0.05, shape) + 0.03 * np.arange(shape[0])[:, None] * grid.spacing
    s.vx[...] = rng.normal(0.0, 0.3, shape)
    s.vy[...] = rng.normal(0.0, 0.3, shape)
    return s


@pytest.mark.parametrize("energy", ["neo-hookean", "linear"])
@pytest.mark.parametrize("degradation", ["kkl", "modified"])
@pytest.mark.parametrize("kinetic", ["g_delta", "g", "one"])
def test_observed_energies_equal_the_definitions(energy, degradation, kinetic):
    grid = Grid(41, 23, 0.2)
    p = ModelParameters(energy=energy, degradation=degradation, kinetic=kinetic, g_delta=1e-2, e_c=0.1, beta=0.28,
                        allow_unstable_g_delta=True)
    s = _random_state(grid, np.float64)
    eta = np.where(np.arange(grid.nx) < 7, 0.3, 0.0) + np.where(np.arange(grid.nx) > 35, 0.1, 0.0)
    ref = discrete_energies(s, p, grid)
    got = observed_energies(s, p, grid, eta)
    for k in ("T", "U_strain", "U_grad", "U_w", "U"):
        assert got[k] == pytest.approx(ref[k], rel=1e-12, abs=1e-14), k
    assert got["p_damp"] == pytest.approx(damping_power(s, p, grid.spacing, eta), rel=1e-12)
    assert got["p_damp"] < 0.0  # a Kelvin damping dissipates
    assert got["max_speed"] == np.sqrt(np.max(s.vx ** 2 + s.vy ** 2))
    assert observed_energies(s, p, grid)["p_damp"] == 0.0  # no damping given


def test_observed_energies_of_a_float32_state_and_any_thread_count():
    grid = Grid(57, 31, 0.2)
    p = ModelParameters(energy="neo-hookean", degradation="kkl", kinetic="g_delta", g_delta=1e-2, e_c=0.1, beta=0.28)
    s = _random_state(grid, np.float32)
    ref = discrete_energies(s, p, grid)  # the definition casts to float64 as well
    n0 = numba.get_num_threads()
    try:
        res = []
        for n in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
            numba.set_num_threads(n)
            res.append(observed_energies(s, p, grid))
    finally:
        numba.set_num_threads(n0)
    assert res[0] == res[-1]  # row partials summed in row order: bitwise the same for any thread count
    for k in ("T", "U_strain", "U_grad", "U_w"):
        assert res[0][k] == pytest.approx(ref[k], rel=1e-12), k
