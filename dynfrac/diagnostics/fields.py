"""Near-tip fields: the nonlinear length ℓ, ε_yy ahead of the tip, the energy budget.

Pure functions of saved node arrays (ny, nx) indexed [j, i]; ``x0``, ``y0`` are
the coordinates of node (0, 0). Units: lengths ξ, strains dimensionless,
energies per unit thickness μ ξ².

Nonlinear length (SPEC "What the paper leaves open"): with e^le the energy's
linearisation (``StrainEnergy.linearisation``) and e^nl = e − e^le,

    r(F) = ‖∂e^nl/∂F‖ / ‖∂e^le/∂F‖ ,     ‖·‖ the Frobenius norm,

evaluated at element centres on the scheme's F (``kernels.operators.element_F``);
𝒜 = Δ² × the number of elements with r > ½ *in intact material* — elements
whose corner-mean φ exceeds ``phi_min`` (½), i.e. outside the broken crack and
the inner process zone, where g would otherwise scale both stresses alike and
the strains of broken material (not elastic) would count — and ℓ = √𝒜.
Elements with ‖∂e^le/∂F‖ = 0 count only if ‖∂e^nl/∂F‖ > 0. For the linear
energy e^nl ≡ 0, so ℓ = 0 exactly.
"""
from __future__ import annotations

import numpy as np

from ..kernels.common import Grid, State
from ..kernels.pointwise import stress_on
from ..kernels.operators import corner_mean, discrete_energies, element_F
from ..model import ENERGIES, ModelParameters


def nonlinearity_ratio(ux, uy, params: ModelParameters, spacing: float) -> np.ndarray:
    """r = ‖∂e^nl/∂F‖ / ‖∂e^le/∂F‖ at element centres, shape (ny−1, nx−1) (0/0 → 0, x/0 → inf)."""
    energy = params.physics.energy
    lin = ENERGIES[energy.linearisation]
    F = element_F(np.asarray(ux, dtype=np.float64), np.asarray(uy, dtype=np.float64), float(spacing))
    P = stress_on(energy, F, params.j_min)
    if energy.name == lin.name:
        return np.zeros_like(F[0])
    Pl = stress_on(lin, F, params.j_min)
    nl = np.sqrt(sum((a - b) ** 2 for a, b in zip(P, Pl)))
    le = np.sqrt(sum(b * b for b in Pl))
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(le > 0, nl / np.where(le > 0, le, 1.0), np.where(nl > 0, np.inf, 0.0))
    return r


def nonlinear_region(ux, uy, phi, params: ModelParameters, spacing: float, *, ratio: float = 0.5,
                     phi_min: float = 0.5) -> np.ndarray:
    """Boolean element mask (ny−1, nx−1) of intact elements (corner-mean φ > phi_min) with r > ratio."""
    r = nonlinearity_ratio(ux, uy, params, spacing)
    intact = corner_mean(np.asarray(phi, dtype=np.float64)) > phi_min
    return intact & (r > ratio)


def nonlinear_length(ux, uy, phi, params: ModelParameters, spacing: float, *, ratio: float = 0.5,
                     phi_min: float = 0.5, region: tuple[float, float, float, float] | None = None,
                     x0: float = 0.0, y0: float = 0.0) -> float:
    """ℓ = √𝒜 (ξ), 𝒜 the intact area where ‖∂e^nl/∂F‖/‖∂e^le/∂F‖ > ``ratio`` (see the module docstring).

    ``region`` = (x_min, x_max, y_min, y_max) restricts 𝒜 to element centres inside it (e.g. a window
    around one tip, away from grips where a large background strain is itself nonlinear).
    """
    h = float(spacing)
    m = nonlinear_region(ux, uy, phi, params, h, ratio=ratio, phi_min=phi_min)
    if region is not None:
        ny, nx = m.shape
        xc = x0 + h * (np.arange(nx) + 0.5)
        yc = y0 + h * (np.arange(ny) + 0.5)
        xm, xM, ym, yM = region
        m = m & ((yc >= ym) & (yc <= yM))[:, None] & ((xc >= xm) & (xc <= xM))[None, :]
    return float(np.sqrt(m.sum() * h * h))


def eps_yy_ahead(ux, uy, spacing: float, tip_x: float, y_row: float = 0.0, *, x0: float = 0.0, y0: float = 0.0,
                 behind: float = 0.0):
    """ε_yy = ∂_y u_y along the line y = ``y_row`` ahead of the tip (Appendix C).

    ε_yy is the scheme's element-centred strain (F_yy − 1 from ``element_F``), linearly interpolated in y
    between the two element rows around ``y_row`` (on a node row, e.g. the strip's y = 0, this is the mean
    of the rows just above and below). Returns (x − tip_x, ε_yy) at the element-centre columns with
    x − tip_x ≥ −``behind``.
    """
    h = float(spacing)
    uy = np.asarray(uy, dtype=np.float64)
    F = element_F(np.asarray(ux, dtype=np.float64), uy, h)
    eyy = F[3] - 1.0
    ny, nx = eyy.shape
    yc = y0 + h * (np.arange(ny) + 0.5)
    xc = x0 + h * (np.arange(nx) + 0.5)
    s = (y_row - yc[0]) / h
    if s < 0 or s > ny - 1:
        raise ValueError(f"eps_yy_ahead: y_row = {y_row} outside the element rows [{yc[0]}, {yc[-1]}]")
    k = min(int(np.floor(s)), ny - 2)
    t = s - k
    prof = (1.0 - t) * eyy[k] + t * eyy[k + 1]
    m = xc - tip_x >= -behind
    return xc[m] - tip_x, prof[m]


def energy_budget(state_arrays, params: ModelParameters, spacing: float, *, dissipated: float | None = None
                  ) -> dict[str, float]:
    """The scheme's discrete energies (``kernels.operators.discrete_energies``; μ ξ² per unit thickness).

    ``state_arrays``: a ``State`` or a mapping with phi, ux, uy, vx, vy. Returns T, U_strain, U_grad, U_w,
    U, and E = T + U; with ``dissipated`` (Σ 2D Δt, e.g. ``State.dissipated``) also dissipated and
    total = E + dissipated (conserved up to the time-stepping error, d(T + U)/dt = −2D).
    """
    if isinstance(state_arrays, State):
        s = state_arrays
        if dissipated is None:
            dissipated = s.dissipated
    else:
        a = {k: np.asarray(state_arrays[k], dtype=np.float64) for k in ("phi", "ux", "uy", "vx", "vy")}
        z = np.zeros_like(a["phi"])
        s = State(a["phi"], a["ux"], a["uy"], a["vx"], a["vy"], z, z.copy())
    ny, nx = s.phi.shape
    out = dict(discrete_energies(s, params, Grid(nx, ny, float(spacing))))
    out["E"] = out["T"] + out["U"]
    if dissipated is not None:
        out["dissipated"] = float(dissipated)
        out["total"] = out["E"] + float(dissipated)
    return out
