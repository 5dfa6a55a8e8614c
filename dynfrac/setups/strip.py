"""The mode-I strip with a treadmill (paper §A.4; SPEC.md § Setups 1).

Strip of height H and width W (ξ), spacing Δ; rows j = 0 … ny−1 with y = 0 on
the centre row (ny is odd), columns with x = x0 + iΔ (x0 moves with the
treadmill). An edge crack lies on y = 0 from the left edge to x = crack_length.
Grips: u_y(±H/2) = ±δ_y, u_x(±H/2) = 0. The initial u is relaxed to
∇·P = 0 with φ fixed and ∂_x u = 0 on the left and right; during the run the
left column mirrors (∂_x of u, v, φ = 0) and the right one is held (v = 0).
The treadmill drops columns on the left and appends the far-field state —
intact, uniformly strained (u_x = 0, u_y = 2δ_y y/H), at rest — on the right.
Kelvin damping η(x) bands at the edges and behind the tip absorb waves.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels.common import Boundaries, Grid, State
from ..model import ENERGIES, ModelParameters, delta_y_from_load, uniaxial_energy_density
from .relax import RelaxationReport, relax


#: ξ added to c_d × elapsed time in the treadmill's shift bound
TREADMILL_MARGIN = 3.0


def nodes_for(length: float, spacing: float, odd: bool = False) -> int:
    n = int(round(length / spacing)) + 1
    if odd and n % 2 == 0:
        n += 1
    return n


def crack_profile(d: np.ndarray, half_width: float) -> np.ndarray:
    """φ as a function of the distance d (ξ) to the crack line: ½(1 + tanh(2(d − w))) with φ = 0 at d ≤ w/2."""
    phi = 0.5 * (1.0 + np.tanh(2.0 * (d - half_width)))
    phi[d <= 0.5 * half_width] = 0.0
    return np.minimum(phi, 1.0)


def damping_ramp(dist: np.ndarray, width: float) -> np.ndarray:
    """0 outside the band, rising smoothly (quadratically) to 1 at its outer edge; dist ≥ 0 is the depth into it."""
    if width <= 0:
        return np.zeros_like(dist)
    s = np.clip(dist / width, 0.0, 1.0)
    return s * s


@dataclass
class DampingBands:
    """Kelvin damping η(x) (units ξ c_s): edge bands and a zone behind the tip."""

    eta: float = 0.05
    left_width: float = 10.0
    right_width: float = 5.0
    behind_tip: float = 20.0
    behind_ramp: float = 10.0

    def profile(self, x: np.ndarray, x_tip: float | None) -> np.ndarray:
        xl, xr = x[0], x[-1]
        prof = np.maximum(damping_ramp(self.left_width - (x - xl), self.left_width),
                          damping_ramp(self.right_width - (xr - x), self.right_width))
        if self.behind_tip > 0 and x_tip is not None and np.isfinite(x_tip):
            prof = np.maximum(prof, damping_ramp((x_tip - self.behind_tip) - x, self.behind_ramp))
        return self.eta * prof


class StripSetup:
    """Geometry, loading, initial state and run-time rules of the treadmill strip."""

    name = "strip"

    def __init__(self, params: ModelParameters, height: float, width: float, spacing: float = 0.2, *,
                 w_over_gamma0: float | None = 2.0, delta_y: float | None = None,
                 crack_length: float | None = None, crack_width: float = 1.0,
                 treadmill: bool = True, damping: DampingBands | None = None,
                 noise: float = 1e-6, seed: int = 0, relax_tol: float = 1e-8, relax_max_iter: int = 50):
        self.params = params
        self.grid = Grid(nodes_for(width, spacing), nodes_for(height, spacing, odd=True), spacing)
        self.height = self.grid.height
        if delta_y is None:
            delta_y = delta_y_from_load(params, self.height, w_over_gamma0)
        self.delta_y = float(delta_y)
        self.strain = 2.0 * self.delta_y / self.height
        self.W = self.height * uniaxial_energy_density(params.energy, self.strain, params.j_min)
        self.crack_length = self.grid.width / 2 if crack_length is None else float(crack_length)
        self.crack_width = float(crack_width)
        self.treadmill = bool(treadmill)
        self.damping_bands = damping or DampingBands()
        self.noise, self.seed = float(noise), int(seed)
        self.relax_tol, self.relax_max_iter = float(relax_tol), int(relax_max_iter)
        self.boundaries = Boundaries(left="mirror", right="fixed")
        self.relax_boundaries = Boundaries(left="mirror", right="mirror")
        self.y = (np.arange(self.grid.ny) - (self.grid.ny - 1) // 2) * spacing
        self.y0 = float(self.y[0])
        self.centre_col = (self.grid.nx - 1) // 2
        #: c_s: the fastest wave of the energy (bounds the treadmill shift per tick)
        self.max_tip_speed = float(ENERGIES[params.energy].c_d)

    # -- coordinates -------------------------------------------------------
    def x_of(self, x0: float) -> np.ndarray:
        return x0 + np.arange(self.grid.nx) * self.grid.spacing

    @property
    def w_over_gamma0(self) -> float:
        return self.W / self.params.Gamma0

    # -- initial state -------------------------------------------------------
    def initial_phi(self) -> np.ndarray:
        x = self.x_of(0.0)[None, :]
        y = self.y[:, None]
        dx = np.maximum(x - self.crack_length, 0.0)
        d = np.sqrt(dx * dx + y * y)
        return crack_profile(d, self.crack_width)

    def far_field(self, state: State | None = None) -> dict[str, np.ndarray]:
        """The column appended by the treadmill: intact, strained, at rest.

        It is the rightmost column of the relaxed initial state (stored in
        ``state.extra['far_field']``), so that it joins the held right edge
        smoothly even when the box is too short for the strain to become
        uniform; without a state, the ideal uniform uniaxial column
        (u_x = 0, u_y = 2δ_y y/H).
        """
        ny = self.grid.ny
        col = {"phi": np.ones(ny), "ux": np.zeros(ny), "uy": self.strain * self.y,
               "vx": np.zeros(ny), "vy": np.zeros(ny), "ax": np.zeros(ny), "ay": np.zeros(ny)}
        ff = state.extra.get("far_field") if state is not None else None
        if ff is not None:
            col["ux"] = np.asarray(ff["ux"], dtype=np.float64)
            col["uy"] = np.asarray(ff["uy"], dtype=np.float64)
        return col

    def initial_state(self, dtype=np.float64, log=None) -> tuple[State, RelaxationReport]:
        """Relaxed initial state (float64 solve, then cast) with the symmetry-breaking noise."""
        g = self.grid
        phi = self.initial_phi()
        ux = np.zeros(g.shape)
        uy = np.repeat((self.strain * self.y)[:, None], g.nx, axis=1)
        stress_scale = float(np.abs(self.params_stress_scale()))
        report = relax(self.params, g, phi, ux, uy, self.relax_boundaries, tol=self.relax_tol,
                       max_iter=self.relax_max_iter, stress_scale=stress_scale, log=log)
        far = {"ux": ux[:, -1].tolist(), "uy": uy[:, -1].tolist()}
        if self.noise > 0:
            rng = np.random.default_rng(self.seed)
            ux[1:-1, 1:-1] += self.noise * rng.standard_normal((g.ny - 2, g.nx - 2))
            uy[1:-1, 1:-1] += self.noise * rng.standard_normal((g.ny - 2, g.nx - 2))
        s = State.zeros(g, dtype)
        s.phi[...] = phi
        s.ux[...] = ux
        s.uy[...] = uy
        s.extra["x0"] = 0.0
        s.extra["far_field"] = far
        return s, report

    def params_stress_scale(self) -> float:
        """|P_yy| of the far-field uniaxial state (μ)."""
        from ..model import ENERGIES

        return ENERGIES[self.params.energy].stress.py_func(1.0, 0.0, 0.0, 1.0 + self.strain, self.params.j_min)[3]

    # -- run-time rules ------------------------------------------------------
    def damping_profile(self, x0: float, x_tip: float | None) -> np.ndarray:
        return self.damping_bands.profile(self.x_of(x0), x_tip)

    def max_shift(self, state: State, t: float | None) -> float:
        """Largest treadmill shift (ξ) physics allows at time t: the fastest wave (c_d of the energy) times
        the time since the previous treadmill check, plus ``TREADMILL_MARGIN``; inf without a time."""
        if t is None:
            return float("inf")
        t_prev = float(state.extra.get("treadmill_t", 0.0))
        return self.max_tip_speed * max(float(t) - t_prev, 0.0) + TREADMILL_MARGIN

    def treadmill_shift(self, state: State, x_tip: float, t: float | None = None) -> int:
        """Shift so that the tip is back at the centre column; returns the columns dropped.

        With the time t (ξ/c_s) the shift is bounded by physics (``max_shift``: a tip cannot outrun c_d, so
        a larger request is a bad tip and must not drop the crack's own region); always by nx − 2. A capped
        shift is counted in ``state.extra['treadmill_capped']``.
        """
        if t is not None:
            bound = self.max_shift(state, t)
            state.extra["treadmill_t"] = float(t)
        else:
            bound = float("inf")
        if not self.treadmill or not np.isfinite(x_tip):
            return 0
        x0 = state.extra.get("x0", 0.0)
        k = int(np.floor((x_tip - x0) / self.grid.spacing)) - self.centre_col
        if k <= 0:
            return 0
        k_phys = int(np.floor(bound / self.grid.spacing + 1e-9)) if np.isfinite(bound) else k
        if k > k_phys:
            state.extra["treadmill_capped"] = int(state.extra.get("treadmill_capped", 0)) + 1
        k = min(k, k_phys, self.grid.nx - 2)
        if k <= 0:
            return 0
        ff = self.far_field(state)
        for name, col in ff.items():
            a = getattr(state, name)
            a[:, :-k] = a[:, k:].copy()
            a[:, -k:] = col[:, None].astype(a.dtype)
        state.extra["x0"] = x0 + k * self.grid.spacing
        return k

    def crack_at_end(self, state: State, x_tip: float, margin: float = 5.0) -> bool:
        """True when a non-treadmill crack has reached the right end (within ``margin`` ξ)."""
        x0 = state.extra.get("x0", 0.0)
        return (not self.treadmill) and np.isfinite(x_tip) and x_tip > x0 + self.grid.width - margin

    def describe(self) -> dict:
        return {"kind": "strip", "nx": self.grid.nx, "ny": self.grid.ny, "spacing": self.grid.spacing,
                "height": self.height, "width": self.grid.width, "delta_y": self.delta_y, "strain": self.strain,
                "W_over_Gamma0": self.w_over_gamma0, "crack_length": self.crack_length,
                "treadmill": self.treadmill}
