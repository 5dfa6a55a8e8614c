"""Near-tip fields: the nonlinear length ℓ, ε_yy ahead of the tip, the energy budget.

``snapshot_measurements`` makes every measurement of one saved snapshot that ``dynfrac.analysis`` stores
(tip, split, ℓ, ε_yy ahead of the tip, the snapshot's Γ_diss).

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
from .branches import snapshot_split
from .jintegral import gamma_from_dissipation
from .tip import locate_tip

DISS_WINDOW = 0.3  # H: the snapshot's Γ_diss integrates |x − x_tip| ≤ 0.3H (as the centred setup's column)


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


def snapshot_measurements(arrays: dict, x0: float, setup, params, v: float) -> dict:
    """Tip, split, ℓ and ε_yy ahead of the tip of one snapshot (what ``dynfrac.analysis`` stores; see its
    module docstring).

    ``arrays``: phi, ux, uy, vx, vy node arrays; ``x0``: x of column 0; ``setup``: the run's setup object
    (for the spacing, y0, H and, for the centred crack, x_centre); v: the tip speed (for Γ_diss).
    """
    h = setup.grid.spacing
    y0 = setup.y0
    H = setup.height
    phi, ux, uy = arrays["phi"], arrays["ux"], arrays["uy"]
    ny, nx = phi.shape
    tip = locate_tip(phi, h, x0, y0, anchor=setup.crack_anchor)  # the crack's own front, not any damage
    out: dict = {"tip": {"x": tip.x, "y": tip.y, "found": bool(tip.found)}}
    try:
        si = snapshot_split(phi, setup, x0)
        out["split_obj"] = si
        out["split"] = {"split": bool(si.split), "n_branches": int(si.n_branches), "split_x": si.split_x,
                        "split_y": si.split_y, "half_angle": si.half_angle, "angles": list(si.angles),
                        "symmetric": bool(si.symmetric) if si.split else None,
                        "branch_tips": [[b.x, b.y] for b in si.branches]}
    except Exception as exc:  # noqa: BLE001 - a degenerate field (e.g. intact) must not stop the analysis
        out["split_obj"] = None
        out["split"] = {"error": f"{type(exc).__name__}: {exc}"}
    # nonlinear length: square of side H/2 around the tip, and the whole grid
    if tip.found:
        region = (tip.x - 0.25 * H, tip.x + 0.25 * H, tip.y - 0.25 * H, tip.y + 0.25 * H)
        out["ell"] = nonlinear_length(ux, uy, phi, params, h, region=region, x0=x0, y0=y0)
    else:
        out["ell"] = float("nan")
    out["ell_full"] = nonlinear_length(ux, uy, phi, params, h)
    # ε_yy(x, 0) ahead of the tip
    if tip.found:
        d, e = eps_yy_ahead(ux, uy, h, tip.x, 0.0, x0=x0, y0=y0, behind=1.0)
        x_right = x0 + (nx - 1) * h
        keep = d <= min(0.5 * H, x_right - tip.x)
        d, e = d[keep], e[keep]
        ahead = d >= 0.5
        strain = float(setup.strain)
        eps = {"x_minus_tip": d, "eps_yy": e, "far_field_strain": strain, "y": 0.0}
        if ahead.any():
            k = int(np.argmin(np.where(ahead, e, np.inf)))
            eps.update({"min": float(e[k]), "x_min": float(d[k]), "negative": bool(np.any(e[ahead] < 0))})
        else:
            eps.update({"min": float("nan"), "x_min": float("nan"), "negative": None})
        out["eps_yy"] = eps
    else:
        out["eps_yy"] = None
    # Γ0 + χ⁻¹ v ∫(∂_xφ)² over the tip's window |x − x_tip| ≤ 0.3H, once that has left the seed's end (whose
    # frozen step in φ would otherwise count; see dynfrac.setups.centered)
    out["Gamma_diss_snapshot"] = float("nan")
    if np.isfinite(v) and v > 0 and tip.found:
        x_lo = tip.x - DISS_WINDOW * H
        if x_lo >= setup.seed_end:
            region = (x_lo, tip.x + DISS_WINDOW * H, -np.inf, np.inf)
            out["Gamma_diss_snapshot"] = gamma_from_dissipation(phi, params, h, v, region=region, x0=x0, y0=y0)
    return out
