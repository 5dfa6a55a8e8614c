"""The centred seed crack for the J-integral (paper Appendix B; SPEC.md § Setups 2).

Geometry. Strip of height H and width W (ξ), spacing Δ; rows j = 0 … ny−1 with
y = 0 on the centre row (ny odd, ``y0 = −H/2``); columns i = 0 … nx−1 at
x = iΔ. **Column 0 is x = 0** (``state.extra['x0'] = 0``, the convention of
the whole run loop, which sets x0 = 0 at the start of every run; there is no
treadmill, so it never moves): the strip centre is ``x_centre`` = (nx−1)Δ/2
(nx is made odd so that it is a node column). A seed crack of half-length
``crack_length`` (default 0.1·W) lies on y = 0 from x_centre − a to
x_centre + a (φ = ½ at distance ``crack_width`` from that segment, as the
strip's seed) and grows both ways. ``locate_tip`` — hence the run's ``x_tip``,
``v``, ``d_over_H`` — tracks the *right-hand* tip (the most advanced φ = ½
point in +x); the left tip is its mirror image up to the symmetry-breaking noise.

Loading and boundaries. Grips u_y(±H/2) = ±δ_y, u_x(±H/2) = 0 (δ_y from 𝒲/Γ0
with 𝒲 = H e(2δ_y/H), as the strip). Left and right columns are no-flux
mirrors (∂_x of u, v, φ = 0) both in the static relaxation and during the run
(``Boundaries('mirror', 'mirror')``). No treadmill: ``treadmill_shift`` is
always 0 and the run ends (``crack_at_end``) when the right tip comes within
``end_margin`` ξ (default: the edge damping band + 2ξ) of the right edge.

Damping. Kelvin damping only in two symmetric edge bands of width
``edge_width`` = max(damping.left_width, damping.right_width) (quadratic ramp to
η at each edge); nothing behind the tip, so the fields seen by the J contours
are undamped. A contour that would reach into a band is not evaluated (NaN).

Measurements (``extra_columns``, written to timeseries.csv each tick by
``observe``; all for the right tip, with the run's smoothed speed v = row['v']):

- ``x_tip_left``: the left tip's x (most advanced φ = ½ point in −x), ξ;
- ``J_b1``, ``J_b2``, ``J_b3``: the dynamic J-integral 𝒥 (μ ξ c_s,
  ``diagnostics.jintegral.j_integral``, elastic + kinetic energy, outward normal)
  over square boxes of sides ``boxes`` = (b1, b2, b3) centred on the tip
  (default 0.3H, 0.45H, 0.6H, each clipped to H − 4Δ). NaN when v is not
  finite, when the box does not fit the undamped part of the grid (its right
  side past W − edge_width), or when it would reach within 2ξ of the left tip;
- ``Jc_b1``, ``Jc_b2``, ``Jc_b3``: the convective part per unit tip speed,
  ∮(U + T) n_x dC (μ ξ), so that 𝒥(v') = J_bk + (v' − v) Jc_bk for any other
  estimate v' of the tip speed (𝒥 is affine in the speed used; e.g. a centred
  rather than the run's trailing 1 ξ/c_s window);
- ``E_b1``, ``E_b2``, ``E_b3``: the elastic + kinetic energy ∫(U + T) dA (μ ξ²) inside
  the same boxes, centred exactly on the tip (fractional coverage of the boundary
  elements, so it varies smoothly as the tip moves; ``box_energy``), with the
  densities of ``j_integral`` (element centres, U = g_e e(F), T = corner mean of
  ½ f|v|²). NaN when the J of that box is. For a non-steady crack the flux into
  the moving box is 𝒥 = vΓ + dE_b/dt, so (𝒥 − dE_b/dt)/v is the fracture energy
  with the non-steady (domain) term removed — ``dynfrac.analysis`` computes it
  from these columns (a time derivative, so not a per-tick quantity);
- ``Gamma_J`` = J_b2 / v (μ ξ): the J-integral fracture energy, middle box (the
  paper's 𝒥/v; exact only for a steady crack);
- ``Gamma_diss`` = Γ0 + χ⁻¹ v ∫(∂_xφ)² dV (μ ξ,
  ``diagnostics.jintegral.gamma_from_dissipation``) over the window
  |x − x_tip| ≤ ``diss_window`` (default 0.3H, half the largest box) of the right
  tip: its dissipation zone (damage elsewhere, e.g. near an edge, is not the
  tip's). ∂_xφ vanishes on a straight wake, but the end of the seed leaves a frozen step in φ (the seed's profile is not the running crack's)
  worth ≈ 0.1–0.2 in ∫(∂_xφ)² — as much as the tip's own 0.2–0.45 — so the
  column is NaN until the window has left the seed end (x_centre + a + 2·crack_width).

Γ_J and Γ_diss are NaN while v is not finite or v ≤ ``min_speed`` (0.02 c_s).

A :class:`dynfrac.setups.base.Setup`: the grid, loading, far field, relaxation skeleton, damping profile and
end-of-box rule are the base class's; this module adds the seed, the symmetric bands and the measurements
(``symmetric_about_centre``, ``measures_gamma``, ``extra_columns`` / ``observe``).
"""
from __future__ import annotations

import numpy as np

from ..diagnostics.jintegral import gamma_from_dissipation, j_integral
from ..diagnostics.tip import locate_tip
from ..kernels.common import Boundaries, State
from ..kernels.pointwise import energy_on
from ..kernels.operators import corner_mean, element_F, mass_factor
from ..model import ModelParameters
from .base import DampingBands, Setup, crack_profile

#: default J-contour box sides as fractions of H
BOX_FRACTIONS = (0.3, 0.45, 0.6)
#: Γ columns are NaN at or below this tip speed (c_s)
MIN_SPEED = 0.02
#: a J box must stay this far (ξ) from the left tip
LEFT_TIP_CLEARANCE = 2.0


def _coverage(centres: np.ndarray, h: float, lo: float, hi: float) -> np.ndarray:
    """Fraction of each cell [c − h/2, c + h/2] inside [lo, hi]."""
    return np.clip(np.minimum(centres + 0.5 * h, hi) - np.maximum(centres - 0.5 * h, lo), 0.0, h) / h


def box_energy(arrays, params: ModelParameters, spacing: float, centre, box: float,
               x0: float = 0.0, y0: float = 0.0) -> float:
    """∫(U + T) dA (μ ξ²) over the square of side ``box`` centred on ``centre`` = (x, y).

    Densities at element centres as in ``diagnostics.jintegral.j_integral`` (U = g_e e(F) elastic,
    T = corner mean of ½ f|v|²); each element weighted by the fraction of its cell inside the square.
    ``arrays``: a ``State`` or a mapping with node arrays phi, ux, uy, vx, vy; x0, y0: coordinates of node (0, 0).
    """
    h = float(spacing)
    get = (lambda k: arrays[k]) if isinstance(arrays, dict) else (lambda k: getattr(arrays, k))
    phi, ux, uy, vx, vy = (np.asarray(get(k), dtype=np.float64) for k in ("phi", "ux", "uy", "vx", "vy"))
    g, dg, _, _ = params.physics.degradation.fn.py_func(phi)
    f = mass_factor(phi, params)
    U = corner_mean(g) * energy_on(params.physics.energy, element_F(ux, uy, h), params.j_min)
    T = corner_mean(0.5 * f * (vx * vx + vy * vy))
    ny, nx = U.shape
    xc, yc = float(centre[0]), float(centre[1])
    wx = _coverage(x0 + h * (np.arange(nx) + 0.5), h, xc - 0.5 * box, xc + 0.5 * box)
    wy = _coverage(y0 + h * (np.arange(ny) + 0.5), h, yc - 0.5 * box, yc + 0.5 * box)
    return float(h * h * (wy @ (U + T) @ wx))


class CenteredSetup(Setup):
    """Geometry, loading, initial state and run-time rules of the centred seed crack."""

    name = "centered"
    boundaries = Boundaries(left="mirror", right="mirror")
    symmetric_about_centre = True
    measures_gamma = True
    odd_width = True
    extra_columns = ["x_tip_left", "J_b1", "J_b2", "J_b3", "Jc_b1", "Jc_b2", "Jc_b3", "E_b1", "E_b2", "E_b3",
                     "Gamma_J", "Gamma_diss"]
    has_treadmill = False
    default_crack_fraction = 0.1
    max_crack_fraction = 0.5  # the seed's half-length: it must end before the right edge
    seed_description = "the centered seed"

    @classmethod
    def free_run_length(cls, width: float, crack_length: float) -> float:
        """From the seed's right end (x_centre + crack_length) to the right edge."""
        return 0.5 * width - crack_length

    def __init__(self, params: ModelParameters, height: float, width: float, spacing: float = 0.2, *,
                 boxes: tuple[float, ...] | None = None, end_margin: float | None = None,
                 min_speed: float = MIN_SPEED, **common):
        """``common``: the keywords of :class:`Setup` (w_over_gamma0, delta_y, crack_length, crack_width,
        damping, noise, seed, relax_tol, relax_max_iter)."""
        super().__init__(params, height, width, spacing, **common)
        self.x_centre = 0.5 * self.grid.width
        if not 0.0 < self.crack_length < self.x_centre:
            raise ValueError(f"centered setup: crack_length (seed half-length) must be in (0, W/2 = "
                             f"{self.x_centre:g}), got {self.crack_length:g}")
        bmax = self.height - 4.0 * spacing
        fr = BOX_FRACTIONS if boxes is None else None
        b = [f * self.height for f in fr] if fr is not None else [float(x) for x in boxes]
        if len(b) != 3 or not all(x > 4 * spacing for x in b):
            raise ValueError(f"centered setup: need three J boxes of side > 4Δ, got {b}")
        self.boxes = tuple(float(min(x, bmax)) for x in b)
        self.end_margin = self.edge_width + 2.0 if end_margin is None else float(end_margin)
        self.diss_window = 0.5 * max(self.boxes)
        self.min_speed = float(min_speed)

    # -- hooks ----------------------------------------------------------------
    def default_crack_length(self) -> float:
        """A tenth of the width (``default_crack_fraction``): the seed spans x_centre ± 0.1 W."""
        return self.default_crack_fraction * self.grid.width

    @property
    def seed_tip_x(self) -> float:
        return self.x_centre + self.crack_length

    @property
    def crack_anchor(self) -> tuple[int, int]:
        """The seed's centre node (centre row, centre column)."""
        return ((self.grid.ny - 1) // 2, int(self.centre_col))

    @property
    def edge_width(self) -> float:
        """ξ: width of each of the two symmetric edge damping bands."""
        return self.damping_bands.left_width

    def make_damping(self, bands: DampingBands) -> DampingBands:
        """Symmetric edge bands of width max(left, right), nothing behind the tip (the J contours must see
        undamped fields), so ``damping_profile`` ignores ``x_tip``."""
        w = float(max(bands.left_width, bands.right_width))
        return DampingBands(bands.eta, w, w, 0.0, 0.0)

    def initial_phi(self) -> np.ndarray:
        """φ of the seed: the strip's tanh profile of the distance to the segment |x − x_c| ≤ a, y = 0."""
        x = ((np.arange(self.grid.nx) - self.centre_col) * self.grid.spacing)[None, :]  # exactly mirror-symmetric
        y = self.y[:, None]
        dx = np.maximum(np.abs(x) - self.crack_length, 0.0)
        return crack_profile(np.sqrt(dx * dx + y * y), self.crack_width)

    def fix_noisy_columns(self, ux: np.ndarray, uy: np.ndarray) -> None:
        """Keep the mirror columns exact after the noise."""
        for a in (ux, uy):
            a[1:-1, 0] = a[1:-1, 1]
            a[1:-1, -1] = a[1:-1, -2]

    # -- measurements --------------------------------------------------------
    def left_tip(self, phi: np.ndarray, x0: float = 0.0) -> float:
        """x of the left tip: the most advanced φ = ½ point in −x."""
        t = locate_tip(np.asarray(phi)[:, ::-1], self.grid.spacing, 0.0, self.y0)
        return float(x0 + self.grid.width - t.x) if t.found else float("nan")

    def box_fits(self, x_tip: float, b: float, x_left: float, x0: float = 0.0) -> bool:
        """The box of side b around the right tip lies in the undamped interior, clear of the left tip."""
        if not (np.isfinite(x_tip) and np.isfinite(x_left)):
            return False
        lo, hi = x_tip - 0.5 * b, x_tip + 0.5 * b
        return bool(lo >= x0 + self.edge_width and hi <= x0 + self.grid.width - self.edge_width - self.grid.spacing
                    and lo >= x_left + LEFT_TIP_CLEARANCE)

    def _crop(self, state: State, x_lo: float, x_hi: float, x0: float):
        """Node arrays of the columns covering [x_lo, x_hi] (plus two), and the x of the first column."""
        h = self.grid.spacing
        i0 = max(0, int(np.floor((x_lo - x0) / h)) - 2)
        i1 = min(self.grid.nx, int(np.ceil((x_hi - x0) / h)) + 3)
        arrs = {k: np.asarray(getattr(state, k)[:, i0:i1], dtype=np.float64) for k in ("phi", "ux", "uy", "vx", "vy")}
        return arrs, x0 + i0 * h

    def observe(self, state: State, row: dict) -> dict:
        """The extra columns for this tick (see the module docstring)."""
        nan = float("nan")
        out = {c: nan for c in self.extra_columns}
        x0 = float(state.extra.get("x0", 0.0))
        x_left = self.left_tip(state.phi, x0)
        out["x_tip_left"] = x_left
        x_tip, y_tip, v = float(row["x_tip"]), float(row["y_tip"]), float(row["v"])
        if not (np.isfinite(x_tip) and np.isfinite(v)):
            return out
        for k, b in enumerate(self.boxes, start=1):
            if not self.box_fits(x_tip, b, x_left, x0):
                continue
            arrs, xc0 = self._crop(state, x_tip - 0.5 * b, x_tip + 0.5 * b, x0)
            try:  # 𝒥 is affine in the speed: 𝒥(v) = Q + v C with Q = 𝒥(0), C = 𝒥(1) − 𝒥(0)
                Q = j_integral(arrs, self.params, self.grid.spacing, (x_tip, y_tip), b, 0.0, xc0, self.y0)
                C = j_integral(arrs, self.params, self.grid.spacing, (x_tip, y_tip), b, 1.0, xc0, self.y0) - Q
            except ValueError:  # the snapped box leaves the crop or grid: not measurable
                continue
            out[f"J_b{k}"] = Q + v * C
            out[f"Jc_b{k}"] = C
            out[f"E_b{k}"] = box_energy(arrs, self.params, self.grid.spacing, (x_tip, y_tip), b, xc0, self.y0)
        if v > self.min_speed:
            out["Gamma_J"] = out["J_b2"] / v if np.isfinite(out["J_b2"]) else nan
            x_lo = x_tip - self.diss_window
            if x_lo >= x0 + self.seed_end:
                region = (x_lo, x_tip + self.diss_window, -np.inf, np.inf)
                out["Gamma_diss"] = gamma_from_dissipation(state.phi, self.params, self.grid.spacing, v,
                                                           region=region, x0=x0, y0=self.y0)
        return out

    def describe_extra(self) -> dict:
        return {"x_centre": self.x_centre, "treadmill": False, "boxes": list(self.boxes),
                "edge_damping_width": self.edge_width, "end_margin": self.end_margin,
                "min_speed": self.min_speed, "diss_window": self.diss_window, "seed_end": self.seed_end,
                "extra_columns": list(self.extra_columns)}
