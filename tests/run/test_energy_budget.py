"""The run's energy budget closes once the damping and the treadmill are booked, and the run's figures
are all written.

With fixed grips nothing else enters: T + U + dissipated + damped + treadmill stays constant up to the
scheme's own O(Δt) energy error and the trapezoid quadrature of the damping power. Without the two
external terms the total drifts by several per cent (the treadmill appends strained columns).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dynfrac import Simulation, load_config
from dynfrac.io import read_timeseries
from dynfrac.plots import run_figures

TINY = Path(__file__).parent / "tiny.toml"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("budget") / "run"
    # a tiny strip whose crack runs far enough for several treadmill shifts; damping on (the default bands)
    cfg = load_config(TINY, ["run.max_steps=4000", "output.timeseries_every=50", "output.fields_every=0.5",
                             "damping.eta=0.5"])
    Simulation(cfg, out, log=lambda m: None).run()
    return out


def test_budget_closes_with_damping_and_treadmill_booked(run):
    ts = read_timeseries(run / "timeseries.csv")
    e_total = np.asarray(ts["E_total"], float)
    e_bal = np.asarray(ts["E_balance"], float)
    damped = np.asarray(ts["damped"], float)
    tread = np.asarray(ts["treadmill"], float)
    assert np.asarray(ts["x_offset"], float)[-1] > 0  # the treadmill did shift
    assert damped[-1] > 0 and np.all(np.diff(damped) >= -1e-15)  # damping only takes energy out
    assert abs(tread[-1]) > 0
    scale = np.max(np.abs(e_total - e_total[0])) + np.max(np.abs(tread)) + damped[-1]
    drift_total = np.max(np.abs(e_total - e_total[0]))
    drift_bal = np.max(np.abs(e_bal - e_bal[0]))
    # the unbooked total is off by the external terms; the booked one closes to a small fraction of them
    assert drift_total > 0.5 * (np.max(np.abs(tread)) + damped[-1]) * 0.5
    assert drift_bal < 0.05 * scale, (drift_bal, scale)
    np.testing.assert_allclose(e_bal, e_total + damped + tread, rtol=1e-12)


def test_every_run_figure_is_written(run):
    names = {p.name for p in run_figures(run)}
    assert names == {"velocity.png", "energy.png", "phi_undeformed.png", "strain_deformed.png", "crack_path.png",
                     "contours.png"}
    for n in names:
        assert (run / "figures" / n).stat().st_size > 5000
