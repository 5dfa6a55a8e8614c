"""Analytic LEFM mode-I near-tip fields of a 2D isotropic linear elastic solid, for checking diagnostics.

Units: μ = ρ = 1 (so c_s = 1), lengths ξ, K in μ ξ^½. The material is the
2D linear elastic solid with shear modulus μ and dilatational speed c_d
(in-plane Lamé constant λ = c_d² − 2; the model's "linear" energy
e = (tr ε)² + tr ε² has λ = 2, c_d = 2). Its in-plane equations are those of
plane strain with Poisson ratio ν = λ / (2(λ + μ)) (ν = 1/3 for c_d = 2).
The crack lies along the negative x-axis, the tip at the origin; fields are
singular at the tip and discontinuous across y = 0, x < 0 (the branch cut of
the square roots, so y → 0± give the upper and lower faces).

- ``williams_mode_i``: the static K-field; G = K² (κ + 1)/(8μ), κ = 3 − 4ν.
- ``steady_mode_i``: the K-field of a crack moving steadily at speed v in +x
  (Yoffe/Freund), from the potentials φ = A Re z_d^{3/2}, ψ = B Im z_s^{3/2},
  z_{d,s} = x + i α_{d,s} y, α_{d,s} = √(1 − v²/c_{d,s}²), traction-free faces
  (B = −2α_d A/(1 + α_s²)) and σ_yy(x > 0, 0) = K/√(2πx);
  G(v) = v² α_d K² / (2 μ c_s² D(v)), D = 4 α_d α_s − (1 + α_s²)²
  (→ K²/(4μ(1 − c_s²/c_d²)) = the static G as v → 0).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq


def poisson_ratio(c_d: float = 2.0) -> float:
    lam = c_d * c_d - 2.0
    return lam / (2.0 * (lam + 1.0))


def williams_mode_i(x, y, K: float, c_d: float = 2.0):
    """Static mode-I displacement (u_x, u_y) at (x, y) (arrays broadcast)."""
    nu = poisson_ratio(c_d)
    kap = 3.0 - 4.0 * nu
    r = np.hypot(x, y)
    th = np.arctan2(y, x)
    a = K / 2.0 * np.sqrt(r / (2.0 * np.pi))
    c, s = np.cos(th / 2.0), np.sin(th / 2.0)
    return a * c * (kap - 1.0 + 2.0 * s * s), a * s * (kap + 1.0 - 2.0 * c * c)


def _alphas(v: float, c_d: float):
    return math.sqrt(1.0 - v * v / (c_d * c_d)), math.sqrt(1.0 - v * v)


def rayleigh_function(v: float, c_d: float = 2.0) -> float:
    """D(v) = 4 α_d α_s − (1 + α_s²)² (positive for 0 < v < c_R)."""
    ad, as_ = _alphas(v, c_d)
    return 4.0 * ad * as_ - (1.0 + as_ * as_) ** 2


def rayleigh_speed(c_d: float = 2.0) -> float:
    """c_R/c_s: the root of D(v) in (0, 1) (0.9325 for c_d = 2)."""
    return brentq(lambda v: rayleigh_function(v, c_d), 0.5, 1.0 - 1e-12, xtol=1e-14)


def _sqrt_branch(z):
    return np.sqrt(z.astype(complex))


def steady_mode_i(x, y, K: float, v: float, c_d: float = 2.0):
    """Steady mode-I K-field of a crack moving at speed v (0 < v < c_R) in +x, in the co-moving frame.

    Returns (u_x, u_y, ∂_t u_x, ∂_t u_y) with ∂_t u = −v ∂_x u (the steady-state relation).
    """
    if not 0.0 < v < rayleigh_speed(c_d):
        raise ValueError(f"steady_mode_i: need 0 < v < c_R, got {v}")
    ad, as_ = _alphas(v, c_d)
    D = rayleigh_function(v, c_d)
    A = 4.0 * K * (1.0 + as_ * as_) / (3.0 * D * math.sqrt(2.0 * math.pi))
    B = -2.0 * ad * A / (1.0 + as_ * as_)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    zd = x + 1j * ad * y
    zs = x + 1j * as_ * y
    sd, ss = _sqrt_branch(zd), _sqrt_branch(zs)
    F1, G1 = 1.5 * A * sd, 1.5 * B * ss  # F'(z_d), G'(z_s)
    with np.errstate(divide="ignore", invalid="ignore"):
        F2, G2 = 0.75 * A / sd, 0.75 * B / ss  # F'', G''
    ux = F1.real + as_ * G1.real
    uy = -ad * F1.imag - G1.imag
    dxux = F2.real + as_ * G2.real
    dxuy = -ad * F2.imag - G2.imag
    return ux, uy, -v * dxux, -v * dxuy


def energy_release_rate(K: float, v: float = 0.0, c_d: float = 2.0) -> float:
    """G (μ ξ) of a mode-I K-field: static for v = 0, steady dynamic otherwise."""
    if v == 0.0:
        nu = poisson_ratio(c_d)
        return K * K * (4.0 - 4.0 * nu) / 8.0
    ad, _ = _alphas(v, c_d)
    return v * v * ad * K * K / (2.0 * rayleigh_function(v, c_d))


def eps_yy_sign_change_speed(c_d: float = 2.0) -> float:
    """Speed above which the singular ε_yy(x > 0, y = 0) ahead of the tip is negative: ½(√(c_d² + 8) − c_d)."""
    return 0.5 * (math.sqrt(c_d * c_d + 8.0) - c_d)
