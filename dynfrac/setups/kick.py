"""A one-off lateral kick of the crack tip: a controlled symmetry-breaking perturbation.

The seeded noise (``setup.noise``) lives in the initial strip only; once the treadmill has replaced every
column the material ahead of the tip carries none. A kick applied when the crack runs at speed tests
directly whether the straight crack is linearly stable: a decaying tip-path deviation measures the decay
rate and wavelength, a growing one the instability.

The kick adds v_y += A exp(−r²/2σ²), r the distance to the tip. A mirror-symmetric crack (about the
crack line) has v_y odd in y; this perturbation is even in y, so it is purely the antisymmetric
(path-deflecting) mode's seed. Lengths in ξ, velocities in c_s.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Kick:
    """time (ξ/c_s), amplitude A (c_s), radius σ (ξ)."""

    time: float
    amplitude: float
    radius: float

    @classmethod
    def from_config(cls, cfg) -> "Kick | None":
        s = cfg.setup
        return None if s.kick_time is None else cls(float(s.kick_time), float(s.kick_amplitude),
                                                    float(s.kick_radius))

    def due(self, t: float, done: bool) -> bool:
        """Whether the kick is to be applied at an observation at time t (once)."""
        return not done and t >= self.time - 1e-12

    def apply(self, vy: np.ndarray, spacing: float, x0: float, y0: float, x_tip: float, y_tip: float) -> float:
        """Add the kick to ``vy`` (ny, nx) in place on interior nodes; returns the peak added velocity."""
        ny, nx = vy.shape
        x = x0 + spacing * np.arange(nx)
        y = y0 + spacing * np.arange(ny)
        r2 = (x[None, :] - x_tip) ** 2 + (y[:, None] - y_tip) ** 2
        bump = self.amplitude * np.exp(-r2 / (2.0 * self.radius ** 2))
        vy[1:-1, 1:-1] += bump[1:-1, 1:-1].astype(vy.dtype)
        return float(bump[1:-1, 1:-1].max())
