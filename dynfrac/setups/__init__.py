"""Setups: geometry, loading, initial state and run-time rules."""
from __future__ import annotations

from .strip import DampingBands, StripSetup


def build_setup(cfg):
    """The setup object described by a validated ``dynfrac.io.Config``."""
    params = cfg.model_params()
    damping = DampingBands(cfg.damping.eta, cfg.damping.left_width, cfg.damping.right_width, cfg.damping.behind_tip)
    common = dict(w_over_gamma0=cfg.loading.w_over_gamma0, delta_y=cfg.loading.delta_y,
                  crack_length=cfg.setup.crack_length, crack_width=cfg.setup.crack_width,
                  damping=damping, noise=cfg.setup.noise, seed=cfg.setup.seed,
                  relax_tol=cfg.setup.relax_tol, relax_max_iter=cfg.setup.relax_max_iter)
    if cfg.setup.kind == "strip":
        treadmill = True if cfg.setup.treadmill is None else cfg.setup.treadmill
        return StripSetup(params, cfg.grid.height, cfg.grid.width, cfg.grid.spacing, treadmill=treadmill, **common)
    if cfg.setup.kind == "centered":
        from .centered import CenteredSetup

        return CenteredSetup(params, cfg.grid.height, cfg.grid.width, cfg.grid.spacing, **common)
    raise ValueError(f"setup.kind: must be 'strip' or 'centered', got {cfg.setup.kind!r}")


__all__ = ["DampingBands", "StripSetup", "build_setup"]
