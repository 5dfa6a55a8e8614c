"""dynfrac: 2D dynamic brittle fracture with the Lagrangian phase-field model.

Quick start::

    from dynfrac import Simulation, load_config
    cfg = load_config(None, ["grid.height=40", "loading.w_over_gamma0=2.0"])
    summary = Simulation(cfg, "runs/demo").run()
"""
__version__ = "0.1.0"


def __getattr__(name):
    if name in ("Simulation", "run"):
        from . import simulation

        return getattr(simulation, name)
    if name in ("load_config", "Config"):
        from . import io

        return getattr(io, name)
    raise AttributeError(name)
