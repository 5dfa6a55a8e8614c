"""The mode-I strip with a treadmill (paper §A.4; SPEC.md § Setups 1).

Strip of height H and width W (ξ), spacing Δ; rows j = 0 … ny−1 with y = 0 on
the centre row (ny is odd), columns with x = x0 + iΔ (x0 moves with the
treadmill). An edge crack lies on y = 0 from the left edge to x = crack_length.
Grips: u_y(±H/2) = ±δ_y, u_x(±H/2) = 0. The initial u is relaxed to
∇·P = 0 with φ fixed and ∂_x u = 0 on the left and right; during the run the
left column mirrors (∂_x of u, v, φ = 0) and the right one is held (v = 0).
The treadmill drops columns on the left and appends the far-field state —
intact, uniformly strained (u_x = 0, u_y = 2δ_y y/H), at rest — on the right.
Kelvin damping η(x) bands at the edges and behind the tip absorb waves.

A :class:`dynfrac.setups.base.Setup`: the grid, loading, far field, relaxation, damping profile and
``describe`` are the base class's; this module adds the edge crack, the treadmill and its far-field column.
"""
from __future__ import annotations

import numpy as np

from ..kernels.common import Boundaries, State
from ..model import ModelParameters
from .base import DampingBands, Setup, crack_profile, damping_ramp, nodes_for  # noqa: F401  (re-exported)


#: ξ added to c_d × elapsed time in the treadmill's shift bound
TREADMILL_MARGIN = 3.0


class StripSetup(Setup):
    """Geometry, loading, initial state and run-time rules of the treadmill strip."""

    name = "strip"
    boundaries = Boundaries(left="mirror", right="fixed")
    has_treadmill = True
    default_crack_fraction = 0.5
    max_crack_fraction = 1.0
    seed_description = "the strip"

    def __init__(self, params: ModelParameters, height: float, width: float, spacing: float = 0.2, *,
                 treadmill: bool = True, **common):
        """``common``: the keywords of :class:`Setup` (w_over_gamma0, delta_y, crack_length, crack_width,
        damping, noise, seed, relax_tol, relax_max_iter)."""
        super().__init__(params, height, width, spacing, **common)
        self.treadmill = bool(treadmill)
        #: c_s: the fastest wave of the energy (bounds the treadmill shift per tick)
        self.max_tip_speed = float(params.c_d)

    @classmethod
    def options_from_config(cls, cfg) -> dict:
        """``setup.treadmill`` (default true)."""
        return {"treadmill": True if cfg.setup.treadmill is None else cfg.setup.treadmill}

    # -- hooks ----------------------------------------------------------------
    def default_crack_length(self) -> float:
        """Half the strip (``default_crack_fraction``): the edge crack ends at x = W/2."""
        return self.default_crack_fraction * self.grid.width

    @property
    def seed_tip_x(self) -> float:
        return self.crack_length

    @property
    def crack_anchor(self) -> str:
        """The edge crack runs in from the left edge: every φ < ½ component touching column 0."""
        return "left"

    def initial_phi(self) -> np.ndarray:
        x = self.x_of(0.0)[None, :]
        y = self.y[:, None]
        dx = np.maximum(x - self.crack_length, 0.0)
        d = np.sqrt(dx * dx + y * y)
        return crack_profile(d, self.crack_width)

    def relaxed_extra(self, ux: np.ndarray, uy: np.ndarray) -> dict:
        """The relaxed rightmost column, which the treadmill appends (``far_field(state)``): it joins the held
        right edge smoothly even when the box is too short for the strain to become uniform."""
        return {"far_field": {"ux": ux[:, -1].tolist(), "uy": uy[:, -1].tolist()}}

    # -- run-time rules ------------------------------------------------------
    def max_shift(self, state: State, t: float | None) -> float:
        """Largest treadmill shift (ξ) physics allows at time t: the fastest wave (c_d of the energy) times
        the time since the previous treadmill check, plus ``TREADMILL_MARGIN``; inf without a time."""
        if t is None:
            return float("inf")
        t_prev = float(state.extra.get("treadmill_t", 0.0))
        return self.max_tip_speed * max(float(t) - t_prev, 0.0) + TREADMILL_MARGIN

    def treadmill_shift(self, state: State, x_tip: float, t: float | None = None) -> int:
        """Shift so that the tip is back at the centre column; returns the columns dropped.

        With the time t (ξ/c_s) the shift is bounded by physics (``max_shift``: a tip cannot outrun c_d, so
        a larger request is a bad tip and must not drop the crack's own region); always by nx − 2. A capped
        shift is counted in ``state.extra['treadmill_capped']``.
        """
        if t is not None:
            bound = self.max_shift(state, t)
            state.extra["treadmill_t"] = float(t)
        else:
            bound = float("inf")
        if not self.treadmill or not np.isfinite(x_tip):
            return 0
        x0 = state.extra.get("x0", 0.0)
        k = int(np.floor((x_tip - x0) / self.grid.spacing)) - self.centre_col
        if k <= 0:
            return 0
        k_phys = int(np.floor(bound / self.grid.spacing + 1e-9)) if np.isfinite(bound) else k
        if k > k_phys:
            state.extra["treadmill_capped"] = int(state.extra.get("treadmill_capped", 0)) + 1
        k = min(k, k_phys, self.grid.nx - 2)
        if k <= 0:
            return 0
        ff = self.far_field(state)
        for name, col in ff.items():
            a = getattr(state, name)
            a[:, :-k] = a[:, k:].copy()
            a[:, -k:] = col[:, None].astype(a.dtype)
        state.extra["x0"] = x0 + k * self.grid.spacing
        return k
