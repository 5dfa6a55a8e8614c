"""Wave speeds of the prestretched far field, pointwise (no grid arrays).

Units: speeds in c_s = √(μ/ρ) (ρ = 1), moduli in μ. Speeds are *referential* (Lagrangian): distance in
the undeformed lattice per unit time, the frame in which the run measures the tip speed dx_tip/dt.

The base state is the strip's far field, uniaxial strain s along y with no lateral strain:
F⁰ = diag(1, 1 + s). Small motions u about it obey ρ ü_i = A_iαjβ ∂_α∂_β u_j with the incremental
(referential) moduli A_iαjβ = ∂²e/∂F_iα∂F_jβ at F⁰ (``incremental_moduli``). For an isotropic energy and a
diagonal F⁰ the only non-zero moduli are (x, y index pairs)

  a11 = A_xxxx, a22 = A_yyyy, a12 = A_xxyy = A_yyxx,
  a55 = A_xyxy (∂u_x/∂y, ∂u_x/∂y), a66 = A_yxyx (∂u_y/∂x, ∂u_y/∂x), ac = A_xyyx = A_yxxy.

For the 2D neo-Hookean energy ½(F:F + 1/J² − 3) at F⁰ = diag(1, λ): a11 = 1 + 3/λ², a22 = 1 + 3/λ⁴,
a12 = 2/λ³, a55 = a66 = 1, ac = 1/λ³. In particular a66 = 1: the shear wave running along x (polarised
along y) is not stiffened by the y-stretch, c_s_prestretched = √a66 = 1 (``shear_speed``); the fastest
bulk wave along x has c_d = √a11 (``dilatational_speed``).

Surface (Rayleigh) wave along x on the half-space y > 0 with the surface y = 0 (normal along y — the crack
faces' direction). Biot/Dowaikh–Ogden form of the incremental problem in the referential description:
u = U exp(ik(x + p y − v t)), Im p > 0. The bulk equations

  (a11 − v² + a55 p²) U_x + b p U_y = 0,  b p U_x + (a66 − v² + a22 p²) U_y = 0,  b = a12 + ac,

give a quadratic in q = p²:  m q² + (a55 X + a22 (a11 − v²) − b²) q + (a11 − v²) X = 0, with
m = a55 a22, X = a66 − v², so S = q1 + q2 = −(a55 X + a22(a11 − v²) − b²)/m, P = q1 q2 = (a11 − v²) X/m.
The surface condition is zero incremental nominal traction, ΔP_xy = a55 ∂_y u_x + ac ∂_x u_y = 0 and
ΔP_yy = a12 ∂_x u_x + a22 ∂_y u_y = 0 (a dead load: the far field's own P⁰_yy, if any, stays applied; this
is the linearisation of the discrete energy U_h that the run integrates). With the mode vectors
U⁽ᵏ⁾ = (X + a22 q_k, −b p_k), the 2 × 2 traction determinant, divided by (p1 − p2) (which removes the
spurious root p1 = p2), is with p1 p2 = −√P (both p_k on the upper half plane, subsonic v):

  F(v) = α c − α d r + m c (S − r) − m d P = 0,  α = a55 X − ac b,  c = a12 X,  d = a22 ac,  r = √P.

F also vanishes at X = 0 (v = √a66) like √X; ``rayleigh_speed`` finds the root of F/√X in
(0, min(√a66, √a11)). For the linear energy (a11 = a22 = 4, a12 = 2, a55 = a66 = ac = 1, c_d = 2c_s) this
is the classical Rayleigh equation and gives c_R = 0.93252 c_s (tests/model/test_waves.py checks it, and
the prestretched roots against a direct complex-determinant root search and against the long-wave
dispersion of the discrete lattice's own Hessian).
"""
from __future__ import annotations

import math

from scipy.optimize import brentq

from .stability import tangent_modulus

# indices of F components in tangent_modulus' ordering (xx, xy, yx, yy)
_XX, _XY, _YX, _YY = 0, 1, 2, 3


def far_field_F(strain: float) -> tuple[float, float, float, float]:
    """F⁰ = diag(1, 1 + s) of uniaxial strain s along y, no lateral strain: (Fxx, Fxy, Fyx, Fyy)."""
    return (1.0, 0.0, 0.0, 1.0 + float(strain))


def incremental_moduli(energy: str, strain: float, j_min: float = 0.2) -> dict[str, float]:
    """The six non-zero incremental moduli (μ) of ``energy`` at F⁰ = diag(1, 1 + s) (see the module docstring).

    Central differences of the energy's own stress function (``model.stability.tangent_modulus``,
    relative error ~1e-9).
    """
    C = tangent_modulus(energy, far_field_F(strain), j_min, h=1e-5)
    return {"a11": float(C[_XX, _XX]), "a22": float(C[_YY, _YY]), "a12": float(C[_XX, _YY]),
            "a55": float(C[_XY, _XY]), "a66": float(C[_YX, _YX]), "ac": float(C[_XY, _YX])}


def shear_speed(energy: str, strain: float, j_min: float = 0.2) -> float:
    """Speed (c_s) of the shear wave running along x (polarised along y) in the prestretched far field: √A_yxyx."""
    return math.sqrt(incremental_moduli(energy, strain, j_min)["a66"])


def dilatational_speed(energy: str, strain: float, j_min: float = 0.2) -> float:
    """Speed (c_s) of the longitudinal wave running along x in the prestretched far field: √A_xxxx."""
    return math.sqrt(incremental_moduli(energy, strain, j_min)["a11"])


def rayleigh_function(v: float, a: dict[str, float]) -> float:
    """F(v)/√X of the module docstring (dimensionless up to μ³); its root in (0, v_lim) is c_R. nan if supersonic."""
    a11, a22, a12, a55, a66, ac = (a[k] for k in ("a11", "a22", "a12", "a55", "a66", "ac"))
    v2 = v * v
    X = a66 - v2
    Y = a11 - v2
    if X <= 0.0 or Y <= 0.0:
        return float("nan")
    b = a12 + ac
    m = a55 * a22
    S = -(a55 * X + a22 * Y - b * b) / m
    P = Y * X / m
    r = math.sqrt(P)
    alpha = a55 * X - ac * b
    c = a12 * X
    d = a22 * ac
    F = alpha * c - alpha * d * r + m * c * (S - r) - m * d * P
    return F / math.sqrt(X)


def rayleigh_speed_from_moduli(a: dict[str, float]) -> float:
    """Surface-wave speed (c_s) for the moduli ``a`` (see ``rayleigh_speed``); nan if no subsonic root."""
    v_lim = math.sqrt(min(a["a66"], a["a11"]))
    lo, hi = 1e-9 * v_lim, v_lim * (1.0 - 1e-12)
    flo, fhi = rayleigh_function(lo, a), rayleigh_function(hi, a)
    if not (math.isfinite(flo) and math.isfinite(fhi)) or flo * fhi > 0.0:
        # scan for a bracket (a root near the limit, or none)
        n = 2000
        prev_v, prev_f = lo, flo
        for k in range(1, n + 1):
            vk = lo + (hi - lo) * k / n
            fk = rayleigh_function(vk, a)
            if math.isfinite(fk) and math.isfinite(prev_f) and prev_f * fk <= 0.0:
                return float(brentq(rayleigh_function, prev_v, vk, args=(a,), xtol=1e-14, rtol=1e-14))
            prev_v, prev_f = vk, fk
        return float("nan")
    return float(brentq(rayleigh_function, lo, hi, args=(a,), xtol=1e-14, rtol=1e-14))


def rayleigh_speed(energy: str, strain: float, j_min: float = 0.2) -> float:
    """Rayleigh speed c_R (c_s) of a surface wave along x on a free surface of normal y in the far field
    F⁰ = diag(1, 1 + s) (see the module docstring). Linear energy: 0.93252 at every strain."""
    return rayleigh_speed_from_moduli(incremental_moduli(energy, strain, j_min))


def far_field_speeds(energy: str, strain: float, j_min: float = 0.2) -> dict[str, float]:
    """{c_s_prestretched, c_R_prestretched, c_d_prestretched, strain} for summary.json."""
    a = incremental_moduli(energy, strain, j_min)
    return {"strain": float(strain), "c_s_prestretched": math.sqrt(a["a66"]),
            "c_R_prestretched": rayleigh_speed_from_moduli(a), "c_d_prestretched": math.sqrt(a["a11"])}


def far_field_damage_warning(params, strain: float) -> str | None:
    """A warning when the intact far field is itself driven to damage: at φ = 1 the phase-field force is
    −g′(1) e_strain − w′(1) e_c, so intact material loses φ where e_strain > −w′(1) e_c / g′(1) (the modified set
    g = φ⁴, w = 1 − φ: e_c/4; KKL: g′(1) = 0, never). ``params``: ModelParameters; ``strain``: the grips' 2δ_y/H.
    None when the far field stays intact."""
    import numpy as np

    from .parameters import uniaxial_energy_density

    g, dg, w, dw = (float(np.asarray(v)) for v in params.physics.degradation.fn.py_func(np.float64(1.0)))
    if not dg > 0.0:
        return None
    threshold = -dw * params.ec / dg  # ec: e_c whether given or derived from gamma0
    e_far = float(uniaxial_energy_density(params.physics.energy, strain, params.j_min))
    if not e_far > threshold:
        return None
    return (f"model.degradation = {params.degradation!r}: the far-field strain energy e_strain = {e_far:.4g} μ "
            f"(grip strain {strain:.4g}) exceeds −w′(1) e_c / g′(1) = {threshold:.4g} μ (g′(1) = {dg:g}), so intact "
            "material away from the crack is damaged too (φ drops below 1 there): lower the load or use "
            "degradation = 'kkl'")
