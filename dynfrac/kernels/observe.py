"""The run's observation of the energies (``Simulation._observe``): ``operators.discrete_energies`` and
``diagnostics.budget.damping_power`` in one compiled, parallel pass over the state (``observe_kernels``).

At the paper's sizes the NumPy definitions cost as much as ≈ 40 steps per row of the time series (measured
on a 1501 × 3001 strip, 2 threads: 65 % of the wall time in the observation at a row every 25 steps); this
pass gives the same numbers (to round-off: the sums are taken in another order) in one read of the state.
Units: energies in μξ² per unit thickness, the damping power in μξ²c_s/ξ, speeds in c_s.
"""
from __future__ import annotations

import numpy as np

from ..model import ModelParameters
from .common import Grid, State

__all__ = ["observed_energies"]


def _module(params: ModelParameters):
    from .cache import kernel_module

    ph = params.physics
    return kernel_module("observe_kernels", energy=ph.energy.name, degradation=ph.degradation.name,
                         kinetic=ph.kinetic.name)


def observed_energies(state: State, params: ModelParameters, grid: Grid, eta_columns=None) -> dict[str, float]:
    """{T, U_strain, U_grad, U_w, U, p_damp, max_speed} of ``state``: the values of
    ``operators.discrete_energies``, ``budget.damping_power`` (0 without damping: ``eta_columns`` None or all 0,
    shape (nx,)) and max |v| over the nodes."""
    h = grid.spacing
    eta = np.zeros(grid.nx) if eta_columns is None else np.ascontiguousarray(eta_columns, dtype=np.float64)
    out = np.zeros(6)
    _module(params).observe(state.phi, state.ux, state.uy, state.vx, state.vy, eta, float(h),
                            float(params.j_min), float(params.g_delta), params.mass == "element", out)
    h2 = h * h
    T, Us, Ug, Uw = 0.5 * out[0] * h2, out[1] * h2, 0.5 * params.kappa * out[2], out[3] * params.ec * h2
    return {"T": float(T), "U_strain": float(Us), "U_grad": float(Ug), "U_w": float(Uw), "U": float(Us + Ug + Uw),
            "p_damp": float(out[4] * h2), "max_speed": float(np.sqrt(out[5]))}
