"""Setups: geometry, loading, initial state and run-time rules.

Every setup is a :class:`Setup` (``base.py``: the shared code and the required hooks); ``build_setup``
makes the one a configuration names (``setup.kind``), ``setup_class`` gives its class.
"""
from __future__ import annotations

from .base import DampingBands, Setup
from .strip import StripSetup

#: the ``setup.kind`` values (``dynfrac.config`` lists them in this order)
SETUP_KINDS = ("strip", "centered")


def setup_class(kind: str) -> type[Setup]:
    """The :class:`Setup` subclass of ``setup.kind``; ValueError for an unknown kind."""
    if kind == "strip":
        return StripSetup
    if kind == "centered":
        from .centered import CenteredSetup

        return CenteredSetup
    raise ValueError(f"setup.kind: must be 'strip' or 'centered', got {kind!r}")


def build_setup(cfg):
    """The setup object described by a validated ``dynfrac.io.Config``."""
    cls = setup_class(cfg.setup.kind)
    params = cfg.model_params()
    damping = DampingBands(cfg.damping.eta, cfg.damping.left_width, cfg.damping.right_width, cfg.damping.behind_tip)
    common = dict(w_over_gamma0=cfg.loading.w_over_gamma0, delta_y=cfg.loading.delta_y,
                  crack_length=cfg.setup.crack_length, crack_width=cfg.setup.crack_width,
                  damping=damping, noise=cfg.setup.noise, seed=cfg.setup.seed,
                  relax_tol=cfg.setup.relax_tol, relax_max_iter=cfg.setup.relax_max_iter)
    common.update(cls.options_from_config(cfg))
    return cls(params, cfg.grid.height, cfg.grid.width, cfg.grid.spacing, **common)


__all__ = ["SETUP_KINDS", "DampingBands", "Setup", "StripSetup", "build_setup", "setup_class"]
