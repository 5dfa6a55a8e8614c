"""The one-off lateral tip kick: it breaks the mirror symmetry that a noise-free strip keeps exactly,
it is applied once, and a run resumed across it is bitwise the run that was not interrupted."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dynfrac import Simulation, load_config
from dynfrac.setups.kick import Kick

TINY = Path(__file__).parents[1] / "run" / "tiny.toml"
BASE = ["setup.noise=0.0", "run.max_steps=600", "output.timeseries_every=100", "run.backend='reference'"]


def test_kick_is_a_gaussian_even_in_y_about_the_tip():
    k = Kick(time=0.0, amplitude=0.02, radius=1.5)
    h, ny, nx = 0.2, 41, 61
    vy = np.zeros((ny, nx))
    y0 = -4.0  # rows symmetric about y = 0
    peak = k.apply(vy, h, 10.0, y0, x_tip=10.0 + 30 * h, y_tip=0.0)
    assert peak == pytest.approx(0.02)
    assert vy[20, 30] == pytest.approx(0.02)
    assert vy[20 + 5, 30] == pytest.approx(0.02 * np.exp(-(5 * h) ** 2 / (2 * 1.5 ** 2)))
    np.testing.assert_allclose(vy, vy[::-1, :], rtol=1e-12, atol=0)  # even in y: the antisymmetric (deflecting) mode
    assert (vy[0] == 0).all() and (vy[:, -1] == 0).all()  # boundary nodes untouched


def _asymmetry(phi):
    return float(np.max(np.abs(phi - phi[::-1, :])))


def _run(tmp, extra):
    cfg = load_config(TINY, BASE + extra)
    sim = Simulation(cfg, tmp, log=lambda m: None)
    sim.run()
    return sim


def test_kick_breaks_the_mirror_symmetry_that_a_noise_free_strip_keeps(tmp_path):
    plain = _run(tmp_path / "plain", [])
    assert _asymmetry(plain.state.phi) < 1e-12  # a noise-free start stays symmetric to round-off
    kicked = _run(tmp_path / "kicked", ["setup.kick_time=0.2", "setup.kick_amplitude=0.05"])
    assert kicked.state.extra["kicked_at_step"] == 300  # first observation at t ≥ 0.2 (steps of 100 × 8e-4)
    assert _asymmetry(kicked.state.phi) > 1e-6
    vy = kicked.state.vy
    assert np.max(np.abs(vy + vy[::-1, :])) > 1e-4  # v_y no longer odd in y


def test_resume_across_the_kick_is_bitwise(tmp_path):
    kick = ["setup.kick_time=0.2", "setup.kick_amplitude=0.05", "output.checkpoint_every=200"]
    ref = _run(tmp_path / "ref", kick)
    # stop at step 200 (before the kick at 300), then resume to 600
    _run(tmp_path / "run", kick + ["run.max_steps=200"])
    cfg = load_config(TINY, BASE + kick)
    sim = Simulation(cfg, tmp_path / "run", resume=True, log=lambda m: None)
    sim.run()
    assert sim.state.extra["kicked_at_step"] == 300
    for name in ("phi", "ux", "uy", "vx", "vy", "ax", "ay"):
        np.testing.assert_array_equal(getattr(sim.state, name), getattr(ref.state, name), err_msg=name)
