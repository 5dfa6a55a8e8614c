"""Print the Δt that is ``FRACTION`` × the mechanical (elastic, light-mass) stability limit of a configuration.

Used by the session-9 stability runs behind the neo-Hookean ``time.dt = "auto"`` fraction
(``validation/time_step_stability.json``):
    python validation/time_step_fraction.py CONFIG|- FRACTION [KEY=VALUE ...]
(``-``: the embedded default configuration). Prints Δt and the φ sub-steps ``"auto"`` would take for it.
"""
from __future__ import annotations

import sys

from dynfrac.config.load import load_config
from dynfrac.model.stability import substeps_for


def main(argv: list[str]) -> None:
    path, frac, overrides = argv[0], float(argv[1]), argv[2:]
    cfg = load_config(None if path == "-" else path, overrides)
    params = cfg.model_params()
    lim = params.stability_limits(cfg.grid.spacing, cfg.far_field_strain())
    dt = frac * lim.mechanical
    print(f"{dt:.6g} {substeps_for(dt, lim.diffusion)}")


if __name__ == "__main__":
    main(sys.argv[1:])
