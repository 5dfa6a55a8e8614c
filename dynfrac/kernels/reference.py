"""Reference backend: the paper's scheme (§A.1–A.2) in vectorised NumPy.

Written to be read against the paper, not for speed. Each function below is
one equation of Appendix A; ``ReferenceStepper.step`` is §A.2 line by line.
The pointwise constitutive law comes from ``dynfrac.model`` (applied to whole
arrays by ``dynfrac.kernels.pointwise``), the scheme's point operators from
``dynfrac.kernels.stencil`` (applied to whole arrays through ``py_func``: the
cpu and cuda kernels inline the same functions), the array operators (F at
element centres, corner/node means, ∇², ∇·, the discrete energies) from
``dynfrac.kernels.operators``.

Arrays are (ny, nx) node arrays or (ny−1, nx−1) element arrays (see
``dynfrac.kernels.common``).
"""
from __future__ import annotations

import numpy as np

from ..model import ModelParameters
from .common import MIRROR, Boundaries, Grid, State, StepperBase, band_from_row_minima
from .operators import corner_mean, discrete_energies, divergence, element_F, laplacian, mass_factor, node_mean
from .pointwise import energy_on, stress_on
from .stencil import beeman_u, beeman_v, phi_euler, phi_rate, released_local

__all__ = ["ReferenceStepper", "phi_band",
           # the backend-neutral operators, re-exported (they live in dynfrac.kernels.operators)
           "corner_mean", "discrete_energies", "divergence", "element_F", "laplacian", "node_mean"]


def _columns(new: np.ndarray, old: np.ndarray, bcs: Boundaries) -> None:
    """Rows 0 and ny−1 are held; left/right columns held or mirrored."""
    left, right = bcs.codes
    new[0, :] = old[0, :]
    new[-1, :] = old[-1, :]
    if left == MIRROR:
        new[1:-1, 0] = new[1:-1, 1]
    else:
        new[1:-1, 0] = old[1:-1, 0]
    if right == MIRROR:
        new[1:-1, -1] = new[1:-1, -2]
    else:
        new[1:-1, -1] = old[1:-1, -1]


def phi_band(phi: np.ndarray) -> tuple[int, int] | None:
    """The node rows [ja, jb) whose φ is sub-stepped: every interior row within one row of a row
    holding some φ < 1 − PHI_BAND_TOL (one enclosing range); None when there is none.

    Outside the band φ and its neighbour rows are within PHI_BAND_TOL of 1; there φ takes one
    forward-Euler step of the reaction terms only, *without* κ∇²φ — the long step would make the
    diffusion term unstable there (measured: with it, the tiny tail deficits grew by ≈ 4× per step
    until every row of the strip sat at 1 − PHI_BAND_TOL). The band grows physically: a row whose φ
    falls below 1 − PHI_BAND_TOL brings its neighbour row in, which then diffuses. What is dropped is
    the diffusion of deficits below PHI_BAND_TOL (energy ≲ 6·PHI_BAND_TOL² e_c per area). Rows ja − 1
    and jb stay at φ_n during the sub-steps. Every backend sub-steps exactly these rows.
    """
    return band_from_row_minima(np.min(phi, axis=1))


class ReferenceStepper(StepperBase):
    """Advance a ``State`` by the scheme of §A.2 in vectorised NumPy.

    Args:
      params: model parameters; grid: the grid; dt: time step (ξ/c_s);
      boundaries: column rules; damping: Kelvin damping η per column, shape
      (nx,), applied as the force ρ f η ∇²v (None: no damping); phi_substeps: forward-Euler
      sub-steps of φ per step on the damaged band (u, v frozen; 1 = the paper's scheme).
    """

    name = "reference"

    def __init__(self, params: ModelParameters, grid: Grid, dt: float, boundaries: Boundaries | None = None,
                 damping: np.ndarray | None = None, check_stability: bool = True, phi_substeps: int = 1):
        self._init_common(params, grid, dt, boundaries, check_stability, phi_substeps)
        self.energy = params.physics.energy
        self.degr = params.physics.degradation.fn.py_func
        self.kin = params.physics.kinetic.fn.py_func
        self.damping = np.zeros(grid.nx) if damping is None else np.asarray(damping, dtype=np.float64)

    # -- pieces -------------------------------------------------------------
    def f_of(self, phi):
        g, dg, _, _ = self.degr(phi)
        return self.kin(g, dg, self.const.g_delta)

    def node_f(self, phi: np.ndarray) -> np.ndarray:
        """The mass factor f_n at the interior nodes, shape (ny−2, nx−2), from the node array φ
        (``operators.mass_factor``): f(φ_n), the paper's nodal mass, or with ``model.mass = "element"`` f of
        the mean g_e of the node's four elements."""
        if self.params.mass == "element":
            return mass_factor(phi, self.params)[1:-1, 1:-1]
        return self.f_of(phi[1:-1, 1:-1])[0]

    def phi_drive_v2(self, vx: np.ndarray, vy: np.ndarray) -> np.ndarray:
        """The |v|² of the φ equation's kinetic term ½f′|v|² at the interior nodes (node arrays in): with the
        nodal mass a node's own |v_n|² (its f depends on its own φ only); with the element mass
        ∂T/∂φ_a = ½ f′(φ_a) Σ_n w_na |v_n|² over the interior nodes n whose f_n holds φ_a (w = 4, 2, 1 over 16:
        the node mean of the corner mean of |v|², boundary nodes counted as 0)."""
        if self.params.mass == "element":
            v2 = np.zeros(vx.shape)
            v2[1:-1, 1:-1] = vx[1:-1, 1:-1] ** 2 + vy[1:-1, 1:-1] ** 2
            return node_mean(corner_mean(v2))
        return vx[1:-1, 1:-1] ** 2 + vy[1:-1, 1:-1] ** 2

    def force(self, ux, uy, g_e):
        """∇·P(u, φ) at interior nodes with P = g_e ∂e/∂F at element centres."""
        F = element_F(ux, uy, self.grid.spacing)
        P = stress_on(self.energy, F, self.const.j_min)
        return divergence(*(g_e * p for p in P), self.grid.spacing)

    def phi_rate(self, phi: np.ndarray, e_node: np.ndarray, v2: np.ndarray, diffuse=None) -> np.ndarray:
        """G = κ∇²φ − g′e − w′e_c + ½f′|v|² at interior nodes (so that χG = ∂tφ before the clamps);
        ``diffuse``: per interior row, whether the κ∇²φ term is kept (default: every row)."""
        c, h = self.const, self.grid.spacing
        g, dg, _, dw = self.degr(phi[1:-1, 1:-1])
        _, df = self.kin(g, dg, c.g_delta)
        kap = c.kappa if diffuse is None else np.where(diffuse, c.kappa, 0.0)[:, None]
        return phi_rate.py_func(kap, laplacian(phi, h), dg, e_node, dw, c.e_c, df, v2)

    def phi_update(self, phi0, e_node, v2, dt, dtype, v2_own=None):
        """φ_{n+1} from φ_n (node array) with e_node, the drive's |v|² ``v2`` (``phi_drive_v2``) and the nodes'
        own |v|² ``v2_own`` (default: ``v2``; interior arrays) frozen; returns (φ_{n+1} rounded to ``dtype`` as
        float64, the energy the update dissipated, ``booked_dissipation``)."""
        c, k = self.const, self.phi_substeps
        I = (slice(1, -1), slice(1, -1))

        def euler(phi, G, chidt):
            new = phi.copy()
            # … and φ ≥ 0: an explicit step can overshoot below 0 where e is large (seen in a split crack's
            # wake at g_δ ≥ 0.1), and g(φ < 0) < 0 is a negative stiffness that blows up in a few steps
            new[I] = phi_euler.py_func(phi[I], chidt, G)
            _columns(new, phi, self.boundaries)
            return new.astype(dtype).astype(np.float64)  # stored precision

        band = phi_band(phi0) if k > 1 else None
        diffuse = None
        if k > 1:  # outside the band one step without κ∇²φ (see phi_band)
            diffuse = np.zeros(phi0.shape[0] - 2, dtype=bool)
            if band is not None:
                diffuse[band[0] - 1:band[1] - 1] = True
        G = self.phi_rate(phi0, e_node, v2, diffuse)
        phi1 = euler(phi0, G, c.chi * dt)
        if band is not None:
            ja, jb = band  # node rows [ja, jb) take k sub-steps; rows ja − 1 and jb are held at φ_n
            rows = slice(ja - 1, jb + 1)
            sub = phi0[rows].copy()
            e_b, v2_b = e_node[ja - 1:jb - 1], v2[ja - 1:jb - 1]
            for _ in range(k):
                Gs = self.phi_rate(sub, e_b, v2_b)
                new = euler(sub, Gs, c.chi * dt / k)
                new[0], new[-1] = sub[0], sub[-1]
                sub = new
            phi1[ja:jb] = sub[1:-1]
        return phi1, self.booked_dissipation(phi0, phi1, e_node, v2 if v2_own is None else v2_own)

    def booked_dissipation(self, phi0, phi1, e_node, v2) -> float:
        """The energy a φ update φ0 → φ1 (node arrays) released, u and the momentum f v frozen (e_node and the
        nodes' own |v|²: interior arrays; f0, f1: ``node_f`` of φ0, φ1), μξ² per unit thickness:

            D = Δ² Σ_interior [−Δg e_node − Δw e_c + ½|v|² f0 (f1 − f0)/f1] − ½κ Σ_edges [(φ1_a − φ1_b)² − (φ0_a − φ0_b)²],

        the edges being those with at least one interior node (the functional whose φ-gradient the rate G is).
        Exact, not the first-order G Δφ: with Δt near the diffusion limit G Δφ over-books by up to ≈ 1.5×
        (measured on the known-answer strip). Sums over sub-steps telescope, so sub-stepping needs no booking of
        its own; where the φ ≥ 0 clamp acts it is exact as well.
        """
        c, h = self.const, self.grid.spacing
        I = (slice(1, -1), slice(1, -1))
        g0, dg0, w0, _ = self.degr(phi0[I])
        g1, dg1, w1, _ = self.degr(phi1[I])
        f0, f1 = self.node_f(phi0), self.node_f(phi1)
        local = released_local.py_func(g0, g1, w0, w1, f0, 1.0 / f1, f1, e_node, c.e_c, v2)

        # horizontal edges of interior rows, vertical edges of interior columns
        grad = float(np.sum(np.diff(phi1[1:-1], axis=1) ** 2 - np.diff(phi0[1:-1], axis=1) ** 2)
                     + np.sum(np.diff(phi1[:, 1:-1], axis=0) ** 2 - np.diff(phi0[:, 1:-1], axis=0) ** 2))
        return float(np.sum(local)) * h * h - 0.5 * c.kappa * grad

    def step(self, s: State, nsteps: int = 1) -> State:
        for _ in range(nsteps):
            self._one(s)
        return s

    def _one(self, s: State) -> None:
        c, h, dt = self.const, self.grid.spacing, self.dt
        dtype = s.dtype
        I = (slice(1, -1), slice(1, -1))  # interior nodes
        phi0 = s.phi.astype(np.float64)
        ux, uy = s.ux.astype(np.float64), s.uy.astype(np.float64)
        vx, vy = s.vx.astype(np.float64), s.vy.astype(np.float64)
        apx, apy = s.ax.astype(np.float64), s.ay.astype(np.float64)

        # phase field: forward Euler, then irreversibility (∂tφ ≤ 0) — in ``phi_substeps`` sub-steps
        # on the damaged band (see ``phi_band``), one step elsewhere
        F = element_F(ux, uy, h)
        e_node = node_mean(energy_on(self.energy, F, c.j_min))
        f0 = self.node_f(phi0)
        phi1, diss = self.phi_update(phi0, e_node, self.phi_drive_v2(vx, vy), dt, dtype,
                                     vx[I] ** 2 + vy[I] ** 2)
        s.dissipated += diss

        # displacement: modified Beeman, two force evaluations
        g1 = self.degr(phi1)[0]
        f1 = self.node_f(phi1)
        g_e = corner_mean(g1)
        rate = (f1 - f0) / dt  # (f(φ_{n+1}) − f(φ_n))/Δt
        eta = self.damping[1:-1][None, :]
        damp_x, damp_y = eta * laplacian(vx, h), eta * laplacian(vy, h)
        Fx, Fy = self.force(ux, uy, g_e)
        anx = (Fx - rate * vx[I]) / f1 + damp_x
        any_ = (Fy - rate * vy[I]) / f1 + damp_y
        ux1, uy1 = ux.copy(), uy.copy()
        dt6 = dt * dt / 6.0
        ux1[I] = beeman_u.py_func(ux[I], vx[I], anx, apx[I], dt, dt6)
        uy1[I] = beeman_u.py_func(uy[I], vy[I], any_, apy[I], dt, dt6)
        _columns(ux1, ux, self.boundaries)
        _columns(uy1, uy, self.boundaries)
        ux1, uy1 = ux1.astype(dtype).astype(np.float64), uy1.astype(dtype).astype(np.float64)
        Fx1, Fy1 = self.force(ux1, uy1, g_e)
        atx = (Fx1 - rate * vx[I]) / f1 + damp_x
        aty = (Fy1 - rate * vy[I]) / f1 + damp_y
        vx1, vy1 = vx.copy(), vy.copy()
        vx1[I] = beeman_v.py_func(vx[I], atx, anx, apx[I], dt / 12.0)
        vy1[I] = beeman_v.py_func(vy[I], aty, any_, apy[I], dt / 12.0)
        _columns(vx1, vx, self.boundaries)
        _columns(vy1, vy, self.boundaries)
        ax1, ay1 = apx.copy(), apy.copy()
        ax1[I], ay1[I] = anx, any_
        _columns(ax1, apx, self.boundaries)
        _columns(ay1, apy, self.boundaries)

        for name, arr in (("phi", phi1), ("ux", ux1), ("uy", uy1), ("vx", vx1), ("vy", vy1), ("ax", ax1), ("ay", ay1)):
            getattr(s, name)[...] = arr
        s.step += 1
