"""The fault injection is test machinery outside the run loop: the loop offers neutral hooks
(``Simulation.hooks``, empty in production) and ``dynfrac.testing.faults`` arms itself through them only
when ``$DYNFRAC_FAULT`` is set (in-process, so fast; the subprocess scenarios are the other files here)."""
import ast
import inspect

import numpy as np

import dynfrac.simulation as simmod
from dynfrac.io import load_config
from dynfrac.testing import faults
from faultkit import STRIP

QUIET = {"log": lambda m: None}


def test_the_run_loop_patches_nothing():
    tree = ast.parse(inspect.getsource(simmod))
    imported = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert "builtins" not in imported
    assert "open" not in {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
    assert simmod.FAULT_ENV == faults.FAULT_ENV == "DYNFRAC_FAULT"


def test_hooks_are_empty_without_the_variable_and_removed_after_a_run(monkeypatch):
    monkeypatch.delenv(faults.FAULT_ENV, raising=False)
    cfg = load_config(STRIP, ["run.max_steps=200"])
    sim = simmod.Simulation(cfg, None, **QUIET)
    assert len(sim.hooks) == 0
    seen = []

    class Probe:
        def after_step(self, sim_, state):
            seen.append(("after_step", state.step))

        def on_end(self, sim_):
            seen.append(("on_end", sim_.state.step))

    sim.hooks.add(Probe())
    sim.run()
    assert seen == [("after_step", 100), ("after_step", 200), ("on_end", 200)]


def test_the_variable_arms_the_fault_through_the_hooks(monkeypatch):
    monkeypatch.setenv(faults.FAULT_ENV, "nan-at-step:100")
    log = []
    sim = simmod.Simulation(load_config(STRIP, ["run.max_steps=300"]), None, log=log.append)
    summary = sim.run()
    assert "fault injection armed: nan-at-step:100" in log
    assert summary["status"] == "non-finite" and summary["step"] == 100
    assert len(sim.hooks) == 0  # removed (and disarmed) when the run ended
    assert not np.isfinite(sim.state.vx).all()
