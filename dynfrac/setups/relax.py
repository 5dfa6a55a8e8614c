"""Static relaxation of u to ∇·P = 0 with φ fixed: Newton's method on the
discrete force balance of the scheme, with the exact sparse Jacobian.

The Jacobian of r(u) = ∇·P (interior nodes) is assembled column-group by
column-group with 18 colour probes (nodes 3 apart in x and y never share a
stencil), by central differences of r — exact for the linear energy, O(h²)
for any other — so any strain energy of ``dynfrac.model`` works unchanged.
Rows 0 and ny−1 are held; left/right columns follow ``Boundaries`` (mirror:
∂_x u = 0). Each Newton step is solved directly (SuperLU) and damped by a
backtracking line search on ‖r‖.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..kernels.common import MIRROR, Boundaries, Grid
from ..kernels.pointwise import stress_on
from ..kernels.reference import corner_mean, divergence, element_F
from ..model import DEGRADATIONS, ENERGIES, ModelParameters


@dataclass
class RelaxationReport:
    """Outcome: ``residual`` = max|∇·P|·Δ / stress scale, per Newton iteration in ``history``."""

    converged: bool
    iterations: int
    residual: float
    history: list
    stress_scale: float

    def as_dict(self) -> dict:
        return {"converged": self.converged, "iterations": self.iterations, "residual": self.residual,
                "history": [float(h) for h in self.history], "stress_scale": self.stress_scale}


class ForceBalance:
    """r(u) = ∇·P(u, φ) at interior nodes for fixed φ, and its sparse Jacobian."""

    def __init__(self, params: ModelParameters, grid: Grid, phi: np.ndarray, boundaries: Boundaries):
        self.params, self.grid, self.bcs = params, grid, boundaries
        g = DEGRADATIONS[params.degradation].fn.py_func(np.asarray(phi, dtype=np.float64))[0]
        self.g_e = corner_mean(g)
        self.energy = ENERGIES[params.energy]
        self.ni = (grid.ny - 2, grid.nx - 2)

    def complete(self, ux: np.ndarray, uy: np.ndarray) -> None:
        """Impose the column rules (in place)."""
        left, right = self.bcs.codes
        for a in (ux, uy):
            if left == MIRROR:
                a[1:-1, 0] = a[1:-1, 1]
            if right == MIRROR:
                a[1:-1, -1] = a[1:-1, -2]

    def residual(self, ux: np.ndarray, uy: np.ndarray):
        F = element_F(ux, uy, self.grid.spacing)
        P = stress_on(self.energy, F, self.params.j_min)
        return divergence(*(self.g_e * p for p in P), self.grid.spacing)

    def _free_columns(self) -> np.ndarray:
        """Mask of interior columns whose nodes are unknowns (fixed columns are not)."""
        nxi = self.ni[1]
        return np.ones(nxi, dtype=bool)

    def jacobian(self, ux: np.ndarray, uy: np.ndarray, h: float = 1e-6) -> sp.csr_matrix:
        nyi, nxi = self.ni
        n = nyi * nxi
        idx = np.arange(n).reshape(nyi, nxi)
        jj, ii = np.meshgrid(np.arange(nyi), np.arange(nxi), indexing="ij")
        rows, cols, vals = [], [], []
        for comp in range(2):
            for cj in range(3):
                for ci in range(3):
                    mask = (jj % 3 == cj) & (ii % 3 == ci)
                    out = []
                    for sgn in (1.0, -1.0):
                        vx, vy = ux.copy(), uy.copy()
                        tgt = vx if comp == 0 else vy
                        tgt[1:-1, 1:-1][mask] += sgn * h
                        self.complete(vx, vy)
                        out.append(self.residual(vx, vy))
                    drx = (out[0][0] - out[1][0]) / (2 * h)
                    dry = (out[0][1] - out[1][1]) / (2 * h)
                    for dj in (-1, 0, 1):
                        for di in (-1, 0, 1):
                            # rows m whose neighbour m+(dj,di) has this colour
                            m = np.zeros((nyi, nxi), dtype=bool)
                            ys = slice(max(0, -dj), nyi - max(0, dj))
                            xs = slice(max(0, -di), nxi - max(0, di))
                            yn = slice(max(0, dj), nyi - max(0, -dj))
                            xn = slice(max(0, di), nxi - max(0, -di))
                            m[ys, xs] = mask[yn, xn]
                            if not m.any():
                                continue
                            mi = idx[m]
                            nb = idx[yn, xn][mask[yn, xn]]
                            for rcomp, d in ((0, drx), (1, dry)):
                                rows.append(2 * mi + rcomp)
                                cols.append(2 * nb + comp)
                                vals.append(d[m])
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        v = np.concatenate(vals)
        keep = v != 0.0
        return sp.csr_matrix((v[keep], (r[keep], c[keep])), shape=(2 * n, 2 * n))


def relax(params: ModelParameters, grid: Grid, phi: np.ndarray, ux: np.ndarray, uy: np.ndarray,
          boundaries: Boundaries, tol: float = 1e-8, max_iter: int = 50, stress_scale: float | None = None,
          log=None) -> RelaxationReport:
    """Newton-relax (ux, uy) in place to ∇·P = 0 at interior nodes, φ fixed.

    Convergence: max|∇·P|·Δ / stress_scale ≤ tol, where stress_scale defaults
    to the largest |g_e P| of the initial state.
    """
    fb = ForceBalance(params, grid, phi, boundaries)
    fb.complete(ux, uy)
    nyi, nxi = fb.ni
    h = grid.spacing

    def norm(res):
        return float(max(np.abs(res[0]).max(), np.abs(res[1]).max()))

    if stress_scale is None:
        F = element_F(ux, uy, h)
        P = stress_on(fb.energy, F, params.j_min)
        stress_scale = float(max(np.abs(fb.g_e * p).max() for p in P)) or 1.0
    if not stress_scale > 1e-300:  # a vanishing load: measure the residual in units of μ
        stress_scale = 1.0
    res = fb.residual(ux, uy)
    hist = [norm(res) * h / stress_scale]
    it = 0
    lu = None  # LU factors of the last Jacobian, reused while Newton converges fast (chord steps)
    while hist[-1] > tol and it < max_iter:
        it += 1
        rhs = -np.stack([res[0], res[1]], axis=-1).reshape(-1)
        if lu is None:
            J = fb.jacobian(ux, uy)
            diag = np.abs(J.diagonal())
            J = J + sp.diags(np.where(diag < 1e-9 * diag.max(), diag.max() * 1e-9, 1e-12 * diag.max()))
            if J.shape[0] <= 3_000_000:
                lu = spla.splu(J.tocsc()).solve
            else:  # pragma: no cover - very large grids: ILU-preconditioned GMRES
                ilu = spla.spilu(J.tocsc(), drop_tol=1e-5, fill_factor=10)
                M = spla.LinearOperator(J.shape, ilu.solve)
                lu = lambda b, J=J, M=M: spla.gmres(J, b, M=M, rtol=1e-10, maxiter=500)[0]  # noqa: E731
        du = lu(rhs)
        du = du.reshape(nyi, nxi, 2)
        step = 1.0
        base = norm(res)
        for _ in range(12):
            tx, ty = ux.copy(), uy.copy()
            tx[1:-1, 1:-1] += step * du[..., 0]
            ty[1:-1, 1:-1] += step * du[..., 1]
            fb.complete(tx, ty)
            trial = fb.residual(tx, ty)
            if np.isfinite(norm(trial)) and norm(trial) < base:
                break
            step *= 0.5
        ux[...], uy[...] = tx, ty
        res = trial
        hist.append(norm(res) * h / stress_scale)
        if log:
            log(f"relaxation: Newton iteration {it}: residual {hist[-1]:.3e} (step {step:g})")
        if hist[-1] > 0.25 * hist[-2]:
            lu = None  # slow or failed chord step: refresh the Jacobian
        if step < 1e-3 and hist[-1] >= hist[-2]:
            break
    return RelaxationReport(hist[-1] <= tol, it, hist[-1], hist, stress_scale)
