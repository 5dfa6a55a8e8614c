"""The energy budget's external terms: the Kelvin damping's power and the treadmill's exchange.

With fixed grips no work enters through the boundary, so over a run
  T + U + dissipated + damped + treadmill = const,
where ``dissipated`` = ∫2D dt (the phase field's dissipation, booked by the kernels every step),
``damped`` = −∫P_damp dt ≥ 0 (the energy the Kelvin bands absorb) and ``treadmill`` = Σ (E before −
E after) over the column shifts (the energy of the dropped columns minus that of the appended
strained ones). The run loop samples P_damp at every observation and integrates it by the trapezoid
rule, so ``damped`` carries an O(Δt_obs²) quadrature error; the other terms are exact.
Energies in μξ² per unit thickness, powers in μξ²c_s/ξ.
"""
from __future__ import annotations

import numpy as np

from ..kernels.operators import laplacian, mass_factor


def damping_power(state, params, spacing: float, eta_columns) -> float:
    """P_damp = Σ_interior f_n η (∇²v)·v Δ² (≤ 0 for a damping that dissipates); ``eta_columns``: (nx,) η per column."""
    eta = np.asarray(eta_columns, dtype=np.float64)
    if not np.any(eta):
        return 0.0
    f = mass_factor(state.phi, params)[1:-1, 1:-1]
    vx, vy = (np.asarray(a, dtype=np.float64) for a in (state.vx, state.vy))
    lap_x, lap_y = laplacian(vx, spacing), laplacian(vy, spacing)
    w = f * eta[1:-1][None, :]
    return float(np.sum(w * (lap_x * vx[1:-1, 1:-1] + lap_y * vy[1:-1, 1:-1]))) * spacing * spacing
