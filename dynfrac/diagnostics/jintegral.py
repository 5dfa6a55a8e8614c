"""The dynamic J-integral and the fracture energy Γ(v) (paper §3, Appendix B).

Units: lengths ξ, speeds c_s, energy densities μ, so 𝒥 is an energy flux per
unit thickness (μ ξ c_s) and Γ = 𝒥/|V| an energy per unit area (μ ξ).

Convention (derived here, and checked by the tests against the analytic
LEFM fields): for a tip moving with velocity V (V = v x̂ for a crack running
in +x),

    𝒥 = ∮_C [ (U + T) V·n + P_ij ∂_t u_i n_j ] dC ,     n the *outward* normal of the
                                                         region enclosed by C,

is the energy flux into the tip region. It is the paper's expression (with
V·n = v n_x). In a steady state ∂_t u = −v ∂_x u, so
𝒥 = v ∮ [(U + T) n_x − P_ij ∂_x u_i n_j] dC; for v → 0 the bracket is Rice's J
(with the outward normal), which equals the energy release rate G, so
Γ(v) = 𝒥/v → Γ0 for a quasi-static crack. For a crack moving in −x, V·n
flips sign with the flux; Γ = 𝒥/|V| stays positive.

Which energy U: the elastic energy g(φ) e(F). The contour crosses the broken
wake behind the tip, where the phase-field energy per unit length of crack,
∫(κ/2 |∇φ|² + w e_c) dy, is the surface energy Γ0 left behind. Counting it
in U (``phase_field_energy=True``) subtracts v·Γ0: the flux then balances
only the dissipation, 𝒥_full = 2D = v (Γ(v) − Γ0) in a steady state. The
default (elastic + kinetic only) gives 𝒥 = v Γ(v), the paper's Γ(v) = 𝒥/v.
Away from the wake both choices agree (φ = 1 there).

Discretisation (consistent with the scheme, §A.1): every density on the
contour is taken at element centres — F from ``kernels.operators.element_F``,
P = g_e ∂e/∂F with g_e the corner mean of g (``pointwise.stress_on``), U = g_e e(F),
T and ∂_t u from the corner means of ½ f|v|² and of v. The box sides are
snapped to the nearest lines of element centres, the corners included, and
each side is integrated with the trapezoid rule.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels.pointwise import energy_on, stress_on
from ..kernels.operators import corner_mean, element_F, mass_factor
from ..model import ModelParameters


def _get(state, name):
    if isinstance(state, dict):
        return np.asarray(state[name], dtype=np.float64)
    return np.asarray(getattr(state, name), dtype=np.float64)


@dataclass(frozen=True)
class Box:
    """A square contour snapped to element centres: element index ranges (inclusive) and its side (ξ)."""

    i_lo: int
    i_hi: int
    j_lo: int
    j_hi: int
    side_x: float
    side_y: float


def snap_box(shape, spacing: float, tip, box: float, x0: float = 0.0, y0: float = 0.0) -> Box:
    """Element-centre index ranges of the square of side ``box`` centred on ``tip`` = (x_c, y_c)."""
    ny, nx = shape
    xc, yc = float(tip[0]), float(tip[1])
    h = float(spacing)
    b = float(box)
    if not b > 0:
        raise ValueError(f"j_integral: box side must be > 0, got {box}")
    i_lo = int(round((xc - 0.5 * b - x0) / h - 0.5))
    i_hi = int(round((xc + 0.5 * b - x0) / h - 0.5))
    j_lo = int(round((yc - 0.5 * b - y0) / h - 0.5))
    j_hi = int(round((yc + 0.5 * b - y0) / h - 0.5))
    if i_lo < 0 or j_lo < 0 or i_hi > nx - 2 or j_hi > ny - 2 or i_hi - i_lo < 2 or j_hi - j_lo < 2:
        raise ValueError(
            f"j_integral: box of side {b:g} around ({xc:g}, {yc:g}) does not fit the grid "
            f"(elements i {i_lo}..{i_hi} of 0..{nx - 2}, j {j_lo}..{j_hi} of 0..{ny - 2})")
    return Box(i_lo, i_hi, j_lo, j_hi, (i_hi - i_lo) * h, (j_hi - j_lo) * h)


def _trap(vals: np.ndarray, h: float) -> float:
    return float(h * (vals.sum() - 0.5 * (vals[0] + vals[-1])))


def _element_fields(state, params: ModelParameters, spacing: float, phase_field_energy: bool):
    h = float(spacing)
    phi = _get(state, "phi")
    ux, uy = _get(state, "ux"), _get(state, "uy")
    energy = params.physics.energy
    degr = params.physics.degradation.fn.py_func
    g, dg, w, _ = degr(phi)
    f = mass_factor(phi, params)
    F = element_F(ux, uy, h)
    g_e = corner_mean(g)
    P = tuple(g_e * p for p in stress_on(energy, F, params.j_min))
    U = g_e * energy_on(energy, F, params.j_min)
    if phase_field_energy:
        Gphi = element_F(phi, np.zeros_like(phi), h)  # (1 + ∂xφ, ∂yφ, 0, 1) by the same stencil
        U = U + 0.5 * params.kappa * ((Gphi[0] - 1.0) ** 2 + Gphi[1] ** 2) + corner_mean(w) * params.ec
    return F, P, U, f


def _contour(density_fn, bx: Box, h: float) -> float:
    """Σ over the four sides of the trapezoid integral of density_fn(j, i, nx, ny) (outward normal)."""
    total = 0.0
    ii = np.arange(bx.i_lo, bx.i_hi + 1)
    jj = np.arange(bx.j_lo, bx.j_hi + 1)
    # bottom (n = −ŷ), top (n = +ŷ), left (n = −x̂), right (n = +x̂)
    total += _trap(density_fn(np.full_like(ii, bx.j_lo), ii, 0.0, -1.0), h)
    total += _trap(density_fn(np.full_like(ii, bx.j_hi), ii, 0.0, 1.0), h)
    total += _trap(density_fn(jj, np.full_like(jj, bx.i_lo), -1.0, 0.0), h)
    total += _trap(density_fn(jj, np.full_like(jj, bx.i_hi), 1.0, 0.0), h)
    return total


def _speed_vector(crack_speed):
    if np.ndim(crack_speed) == 0:
        return float(crack_speed), 0.0
    vx, vy = crack_speed
    return float(vx), float(vy)


def j_integral(state_arrays, params: ModelParameters, spacing: float, tip, box: float, crack_speed,
               x0: float = 0.0, y0: float = 0.0, *, phase_field_energy: bool = False) -> float:
    """The dynamic J-integral 𝒥 (μ ξ c_s) over a square of side ``box`` (ξ) centred on ``tip``.

    Args:
      state_arrays: a ``State`` or a mapping with node arrays phi, ux, uy, vx, vy (ny, nx).
      params: model parameters; spacing: Δ (ξ).
      tip: (x_c, y_c) box centre (ξ), usually the tip.
      box: side b (ξ); snapped to element-centre lines.
      crack_speed: tip velocity, a number (along x) or (V_x, V_y) (c_s).
      x0, y0: coordinates of node (0, 0).
      phase_field_energy: include κ/2|∇φ|² + w e_c in U (see the module docstring: then 𝒥 = v(Γ − Γ0)).

    Returns 𝒥; the fracture energy is Γ = 𝒥/|V| (``fracture_energy``).
    """
    h = float(spacing)
    phi = _get(state_arrays, "phi")
    vx_n, vy_n = _get(state_arrays, "vx"), _get(state_arrays, "vy")
    bx = snap_box(phi.shape, h, tip, box, x0, y0)
    _, P, U, f = _element_fields(state_arrays, params, h, phase_field_energy)
    T = corner_mean(0.5 * f * (vx_n * vx_n + vy_n * vy_n))
    ve_x, ve_y = corner_mean(vx_n), corner_mean(vy_n)
    Vx, Vy = _speed_vector(crack_speed)
    Pxx, Pxy, Pyx, Pyy = P

    def dens(j, i, nx_, ny_):
        tx = Pxx[j, i] * nx_ + Pxy[j, i] * ny_  # P_xj n_j
        ty = Pyx[j, i] * nx_ + Pyy[j, i] * ny_
        return (U[j, i] + T[j, i]) * (Vx * nx_ + Vy * ny_) + tx * ve_x[j, i] + ty * ve_y[j, i]

    return _contour(dens, bx, h)


def fracture_energy(state_arrays, params: ModelParameters, spacing: float, tip, box: float, crack_speed,
                    x0: float = 0.0, y0: float = 0.0) -> float:
    """Γ(v) = 𝒥/|V| (μ ξ); nan for a resting tip."""
    Vx, Vy = _speed_vector(crack_speed)
    speed = float(np.hypot(Vx, Vy))
    if speed == 0.0:
        return float("nan")
    return j_integral(state_arrays, params, spacing, tip, box, (Vx, Vy), x0, y0) / speed


def static_j_integral(ux, uy, phi, params: ModelParameters, spacing: float, tip, box: float,
                      x0: float = 0.0, y0: float = 0.0, *, phase_field_energy: bool = False) -> float:
    """Rice's J = ∮ (U n_x − P_ij ∂_x u_i n_j) dC (μ ξ), outward normal: the energy release rate of a
    static (or quasi-static) crack pointing in +x. ∂_x u at element centres from ``element_F``.

    The steady-state limit of ``j_integral``/v for v → 0 (kinetic energy dropped).
    """
    h = float(spacing)
    state = {"phi": phi, "ux": ux, "uy": uy}
    phi = np.asarray(phi, dtype=np.float64)
    bx = snap_box(phi.shape, h, tip, box, x0, y0)
    F, P, U, _ = _element_fields(state, params, h, phase_field_energy)
    dxux, dxuy = F[0] - 1.0, F[2]  # ∂u_x/∂x, ∂u_y/∂x
    Pxx, Pxy, Pyx, Pyy = P

    def dens(j, i, nx_, ny_):
        tx = Pxx[j, i] * nx_ + Pxy[j, i] * ny_
        ty = Pyx[j, i] * nx_ + Pyy[j, i] * ny_
        return U[j, i] * nx_ - tx * dxux[j, i] - ty * dxuy[j, i]

    return _contour(dens, bx, h)


def gamma_from_dissipation(phi, params: ModelParameters, spacing: float, v: float, *,
                           region: tuple[float, float, float, float] | None = None,
                           x0: float = 0.0, y0: float = 0.0) -> float:
    """Γ(v) = Γ0 + χ⁻¹ v ∫ (∂_x φ)² dV (paper Eq. for Γ(v); μ ξ), for a steady crack moving in x.

    ∂_x φ by central differences at interior columns (one-sided at the edge columns, as
    ``numpy.gradient``), integrated with weight Δ² per node. ``region`` = (x_min, x_max, y_min, y_max)
    restricts the integral (e.g. to one tip of the centred seed crack); v is the speed |v| (c_s).
    """
    phi = np.asarray(phi, dtype=np.float64)
    h = float(spacing)
    dphix = np.gradient(phi, h, axis=1)
    integrand = dphix * dphix
    if region is not None:
        ny, nx = phi.shape
        x = x0 + h * np.arange(nx)
        y = y0 + h * np.arange(ny)
        xm, xM, ym, yM = region
        m = ((y >= ym) & (y <= yM))[:, None] & ((x >= xm) & (x <= xM))[None, :]
        integrand = np.where(m, integrand, 0.0)
    return float(params.Gamma0 + abs(v) / params.chi * integrand.sum() * h * h)
