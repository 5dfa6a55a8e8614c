"""run.stop_after_split: the run stops once two branches have run past the split point."""
import numpy as np
import pytest

from dynfrac import Simulation
from dynfrac.config import config_from_dict
from tests.diagnostics.test_diag_branches import y_field

HEIGHT, WIDTH = 20.0, 40.0


def _sim(limit):
    cfg = config_from_dict({"grid": {"height": HEIGHT, "width": WIDTH}, "time": {"dt": 8e-4, "phi_substeps": 1},
                            "run": {"stop_after_split": limit,
                            "progress": False}, "output": {"timeseries_every": 100, "figures": False}})
    sim = Simulation(cfg, log=lambda m: None)
    state, _ = sim._initial()
    return sim, state


def _first_check_step(sim):
    """The first tick whose interval ((step − every)Δt, stepΔt] contains t = 1 ξ/c_s."""
    return int(np.ceil(1.0 / sim.dt / sim.every)) * sim.every


def _with_phi(state, phi, step):
    assert phi.shape == state.phi.shape
    state.phi[...] = phi
    state.step = step
    return state


@pytest.fixture(scope="module")
def sims():
    return {lim: _sim(lim) for lim in (20.0, 30.0)}


def _y(th_up, th_lo, length=28.0):
    phi, x0, y0 = y_field(th_up, th_lo, xs=10.0, length=length, width=WIDTH, height=HEIGHT, x0=0.0)
    assert y0 == -HEIGHT / 2
    return phi


def test_symmetric_split_stops_once_branches_are_far_enough(sims):
    sim, state = sims[20.0]
    step = _first_check_step(sim)
    _with_phi(state, _y(20.0, -20.0), step)
    reason = sim._split_check(state)
    assert reason is not None and reason.startswith("tip-split at x = ")
    assert 9.0 <= float(reason.split("x = ")[1].split(" ")[0]) <= 12.5  # the fork, drawn at x = 10
    # the same field, limit 30 ξ: the branches (≈ 26 ξ past the split) have not run far enough
    sim30, state30 = sims[30.0]
    _with_phi(state30, _y(20.0, -20.0), step)
    assert sim30._split_check(state30) is None


def test_frustrated_side_branch_and_straight_crack_do_not_stop(sims):
    sim, state = sims[20.0]
    step = _first_check_step(sim)
    _with_phi(state, _y(0.0, None), step)  # straight crack
    assert sim._split_check(state) is None
    phi = np.minimum(_y(0.0, None), _y(None, 35.0, length=5.0))  # a side branch that stalled after 5 ξ
    _with_phi(state, phi, step)
    assert sim._split_check(state) is None


def test_checked_only_on_ticks_that_cross_the_interval(sims):
    sim, state = sims[20.0]
    step = _first_check_step(sim)
    _with_phi(state, _y(20.0, -20.0), step + sim.every)  # the tick after: no check, no stop
    assert sim._split_check(state) is None
