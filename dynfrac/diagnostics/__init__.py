"""Crack measurements: pure functions of saved data (φ, u, v fields; tip paths).

tip          -- tip location (φ = ½ contour), smoothed velocity
oscillation  -- oscillation detection, wavelength λ, amplitude A, onset; a time series' path measurements
branches     -- tip-splitting: branch tips, half-angle, symmetry; branch switches in a tip path
state        -- crack-state classification (straight / oscillatory / tip-split / tip-split-after-oscillation)
jintegral    -- the J-integral 𝒥 and Γ(v) = 𝒥/v; Γ(v) from the dissipation
fields       -- nonlinear length ℓ, ε_yy ahead of the tip, energy budget; one snapshot's measurements
gamma        -- Γ(v) series and binning; Γ(v) estimators from a centred run's time series
lefm         -- analytic LEFM reference fields (tests, studies)
"""
from .tip import Tip, locate_tip, row_fronts, smoothed_velocity

__all__ = ["Tip", "locate_tip", "row_fronts", "smoothed_velocity"]
