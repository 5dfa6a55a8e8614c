"""Static relaxation of u to ∇·P = 0 with φ fixed: Newton's method on the
discrete force balance of the scheme, with the exact sparse Jacobian.

The Jacobian of r(u) = ∇·P (interior nodes) is assembled column-group by
column-group with 18 colour probes (nodes 3 apart in x and y never share a
stencil), by central differences of r — exact for the linear energy, O(h²)
for any other — so any strain energy of ``dynfrac.model`` works unchanged.
Rows 0 and ny−1 are held; left/right columns follow ``Boundaries`` (mirror:
∂_x u = 0). Every Newton step is damped by a backtracking line search on
‖r‖∞.

Two linear solvers (``solver=``):

* ``"direct"`` — SuperLU, with the factors of the last Jacobian reused while
  Newton converges fast (chord steps). Its fill grows like n^1.5: fast below
  ~10⁵ nodes, but 12 GB and 11 min at 10⁶ nodes.
* ``"krylov"`` — inexact Newton–Krylov: restarted GMRES (the Jacobian is
  symmetric — the Hessian of the discrete energy — except in the rows next
  to mirror columns, where the one-sided ∂_x u = 0 rule is not a gradient),
  right-preconditioned by a PyAMG smoothed-aggregation V-cycle built on the
  2×2-block (BSR) Jacobian with the three rigid-body modes as near-null
  space, and linear tolerances from the Eisenstat–Walker forcing rule, so
  that the early solves are loose. Memory and time grow ~linearly in n.

``"auto"`` (the default) picks the direct solver below
``DIRECT_MAX_UNKNOWNS`` unknowns and the Krylov one above.

The Jacobian is assembled straight into a block-sparse (BSR, 2×2 blocks,
dofs interleaved 2·node + component) matrix whose pattern — the 3×3 node
stencil, less the blocks that vanish because every element the two nodes
share has g = 0 — is built once per relaxation; each probe writes into the
preallocated block array through strided slices (≈ 0.4 kB per node in all).
Both solvers add the same tiny diagonal shift (10⁻⁹·max|J_ii| on the
near-zero diagonal of fully broken nodes, whose rows and columns vanish;
10⁻¹²·max|J_ii| elsewhere).
"""
from __future__ import annotations

import math
import resource
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..kernels.common import MIRROR, Boundaries, Grid
from ..kernels.pointwise import stress_on
from ..kernels.reference import corner_mean, divergence, element_F
from ..model import DEGRADATIONS, ENERGIES, ModelParameters

#: "auto" uses SuperLU below this many unknowns (2 per interior node), the AMG-preconditioned Krylov solver above.
DIRECT_MAX_UNKNOWNS = 200_000
SOLVERS = ("auto", "direct", "krylov")

# the 3×3 node stencil, block k = 3(dj + 1) + (di + 1); k = 4 is the diagonal
OFFSETS = tuple((dj, di) for dj in (-1, 0, 1) for di in (-1, 0, 1))
DIAG = 4


def _peak_rss_bytes() -> int:
    """High-water mark of this process's resident set (bytes)."""
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(r if sys.platform == "darwin" else r * 1024)


@dataclass
class RelaxationReport:
    """Outcome: ``residual`` = max|∇·P|·Δ / stress scale, per Newton iteration in ``history``.

    ``solver`` is the linear solver used ("direct" or "krylov"), ``linear_iterations`` the
    Krylov iterations of every Newton step (direct: 0 for a fresh factorisation's solve, −1 for
    a chord step with reused factors). ``wall_s`` and ``peak_rss_bytes`` (the process's
    high-water mark after the relaxation) are measurements, not results: they are left out of
    ``as_dict`` so that the stored report is reproducible bit for bit.
    """

    converged: bool
    iterations: int
    residual: float
    history: list
    stress_scale: float
    solver: str = "direct"
    linear_iterations: list = field(default_factory=list)
    preconditioner_setups: int = 0
    wall_s: float = float("nan")
    peak_rss_bytes: int = 0

    def as_dict(self) -> dict:
        return {"converged": bool(self.converged), "iterations": int(self.iterations),
                "residual": float(self.residual), "history": [float(h) for h in self.history],
                "stress_scale": float(self.stress_scale), "solver": str(self.solver),
                "linear_iterations": [int(k) for k in self.linear_iterations],
                "preconditioner_setups": int(self.preconditioner_setups)}


class ForceBalance:
    """r(u) = ∇·P(u, φ) at interior nodes for fixed φ, and its sparse Jacobian."""

    def __init__(self, params: ModelParameters, grid: Grid, phi: np.ndarray, boundaries: Boundaries):
        self.params, self.grid, self.bcs = params, grid, boundaries
        g = DEGRADATIONS[params.degradation].fn.py_func(np.asarray(phi, dtype=np.float64))[0]
        self.g_e = corner_mean(g)
        self.energy = ENERGIES[params.energy]
        self.ni = (grid.ny - 2, grid.nx - 2)
        self._pattern = None

    @property
    def unknowns(self) -> int:
        return 2 * self.ni[0] * self.ni[1]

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

    # -- the block pattern ---------------------------------------------------
    def pattern(self):
        """(indptr, indices, pos): BSR pattern of the Jacobian; ``pos[k]`` (nyi, nxi) int32 is the
        block index of offset k of every row node, −1 where the block is absent."""
        if self._pattern is not None:
            return self._pattern
        nyi, nxi = self.ni
        live = self.g_e != 0.0  # elements (ny−1, nx−1); interior node (j, i) has elements [j:j+2, i:i+2]
        keep = np.zeros((nyi, nxi, 9), dtype=bool)
        for k, (dj, di) in enumerate(OFFSETS):
            # rows m with the neighbour m + (dj, di) inside the unknowns
            ys = slice(max(0, -dj), nyi - max(0, dj))
            xs = slice(max(0, -di), nxi - max(0, di))
            if k == DIAG:
                keep[..., k] = True  # always stored: it takes the diagonal shift
                continue
            # elements shared by node m (elements rows j..j+1) and its neighbour (j+dj..j+dj+1)
            ey = [0, 1] if dj == 0 else ([1] if dj == 1 else [0])
            ex = [0, 1] if di == 0 else ([1] if di == 1 else [0])
            shared = np.zeros((nyi, nxi), dtype=bool)
            for a in ey:
                for b in ex:
                    shared |= live[a:a + nyi, b:b + nxi]
            keep[ys, xs, k] = shared[ys, xs]
        counts = keep.sum(axis=2, dtype=np.int64).reshape(-1)
        indptr = np.zeros(nyi * nxi + 1, dtype=np.int64)
        np.cumsum(counts, out=indptr[1:])
        nnzb = int(indptr[-1])
        itype = np.int32 if max(nnzb, nyi * nxi) < 2**31 - 1 else np.int64
        indptr = indptr.astype(itype)
        flat = keep.reshape(-1)
        pos_all = np.cumsum(flat, dtype=np.int64).astype(itype) - 1
        pos_all[~flat] = -1
        pos_all = pos_all.reshape(nyi, nxi, 9)
        indices = np.empty(nnzb, dtype=itype)
        node = np.arange(nyi * nxi, dtype=itype).reshape(nyi, nxi)
        pos = []
        for k, (dj, di) in enumerate(OFFSETS):
            p = np.ascontiguousarray(pos_all[..., k])
            sel = p >= 0
            indices[p[sel]] = (node + (dj * nxi + di))[sel]
            pos.append(p)
        del pos_all, keep, flat
        self._pattern = (indptr, indices, pos)
        return self._pattern

    # -- the Jacobian ------------------------------------------------------------
    def jacobian_bsr(self, ux: np.ndarray, uy: np.ndarray, h: float = 1e-6, out: np.ndarray | None = None):
        """The Jacobian ∂r/∂u as a BSR matrix with 2×2 blocks (row/column 2·node + component).

        ``out``: a block array (nnzb, 2, 2) to fill in place (e.g. the previous Jacobian's data).
        ``ux``, ``uy`` must satisfy the column rules; they are perturbed and restored exactly.
        """
        nyi, nxi = self.ni
        indptr, indices, pos = self.pattern()
        nnzb = len(indices)
        data = np.zeros((nnzb, 2, 2)) if out is None else out
        if out is not None:
            data[...] = 0.0
        for comp in range(2):
            tgt = ux if comp == 0 else uy
            for cj in range(3):
                for ci in range(3):
                    sl = (slice(1 + cj, nyi + 1, 3), slice(1 + ci, nxi + 1, 3))
                    orig = tgt[sl].copy()
                    out_ = []
                    for sgn in (1.0, -1.0):
                        tgt[sl] = orig + sgn * h
                        self.complete(ux, uy)
                        out_.append(self.residual(ux, uy))
                    tgt[sl] = orig
                    self.complete(ux, uy)
                    drx = (out_[0][0] - out_[1][0]) / (2 * h)
                    dry = (out_[0][1] - out_[1][1]) / (2 * h)
                    del out_
                    for k, (dj, di) in enumerate(OFFSETS):
                        # rows m whose neighbour m + (dj, di) is a node of this colour
                        y0 = (cj - dj) % 3
                        x0 = (ci - di) % 3
                        if y0 < -dj:
                            y0 += 3
                        if x0 < -di:
                            x0 += 3
                        ys = slice(y0, nyi - max(0, dj), 3)
                        xs = slice(x0, nxi - max(0, di), 3)
                        p = pos[k][ys, xs]
                        sel = p >= 0
                        ps = p[sel]
                        if ps.size == 0:
                            continue
                        data[ps, 0, comp] = drx[ys, xs][sel]
                        data[ps, 1, comp] = dry[ys, xs][sel]
        n = 2 * nyi * nxi
        return sp.bsr_matrix((data, indices, indptr), shape=(n, n), copy=False)

    def jacobian(self, ux: np.ndarray, uy: np.ndarray, h: float = 1e-6) -> sp.csr_matrix:
        """The Jacobian as CSR with the exact zeros dropped (the matrix SuperLU factorises)."""
        ux, uy = ux.copy(), uy.copy()
        self.complete(ux, uy)
        J = self.jacobian_bsr(ux, uy, h).tocsr()
        J.eliminate_zeros()
        return J

    def diagonal_shift(self, J: sp.bsr_matrix) -> None:
        """Add the tiny diagonal shift in place (fully broken nodes have zero rows and columns)."""
        _, _, pos = self.pattern()
        d = J.data[pos[DIAG].reshape(-1)]  # (n_nodes, 2, 2) copies of the diagonal blocks
        diag = np.abs(np.stack([d[:, 0, 0], d[:, 1, 1]], axis=1))
        dmax = float(diag.max()) if diag.size else 0.0
        shift = np.where(diag < 1e-9 * dmax, dmax * 1e-9, 1e-12 * dmax)
        p = pos[DIAG].reshape(-1)
        J.data[p, 0, 0] += shift[:, 0]
        J.data[p, 1, 1] += shift[:, 1]

    def near_null_space(self) -> np.ndarray:
        """Near-null space for AMG, (2n, 6), interleaved: the two translations and the rotation,
        and the same three for the hourglass modes.

        The element gradient (A.5) averages the corner differences, so the checkerboard
        s = (−1)^(i+j) times a constant vector has F = I in every element: the Jacobian has a
        second, oscillatory family of low-energy modes, s·(smooth field), whose zero-energy
        members are s·e_x, s·e_y and s·(x, −y) (the rigid modes of the swapped gradient
        (∂_y, ∂_x) that F sees). Without them the AMG V-cycle barely reduces these modes
        (≈ 190 GMRES iterations for 10⁻⁸ on a 200×400 strip, 12–17 with them).
        """
        nyi, nxi = self.ni
        h = self.grid.spacing
        y = ((np.arange(nyi) - 0.5 * (nyi - 1)) * h)[:, None]
        x = ((np.arange(nxi) - 0.5 * (nxi - 1)) * h)[None, :]
        s = 1.0 - 2.0 * ((np.arange(nyi)[:, None] + np.arange(nxi)[None, :]) % 2)
        B = np.zeros((nyi, nxi, 2, 6))
        B[..., 0, 0] = 1.0
        B[..., 1, 1] = 1.0
        B[..., 0, 2] = -y
        B[..., 1, 2] = x
        B[..., 0, 3] = s
        B[..., 1, 4] = s
        B[..., 0, 5] = s * x
        B[..., 1, 5] = -s * y
        return B.reshape(-1, 6)


# --------------------------------------------------------------------------- linear solvers
class _Direct:
    """SuperLU factors of the last Jacobian, reused while Newton converges fast (chord steps)."""

    name = "direct"

    def __init__(self, fb: ForceBalance):
        self.fb, self.lu, self.setups = fb, None, 0

    def solve(self, ux, uy, rhs, eta):
        fresh = self.lu is None
        if fresh:
            J = self.fb.jacobian_bsr(ux, uy)
            self.fb.diagonal_shift(J)
            J = J.tocsc()
            J.eliminate_zeros()
            self.lu = spla.splu(J)
            self.setups += 1
            del J
        return self.lu.solve(rhs), (0 if fresh else -1)

    def step_result(self, ratio: float) -> None:
        if ratio > 0.25:
            self.lu = None  # slow or failed chord step: refresh the Jacobian

    def fresh(self) -> bool:
        return self.lu is None


class _Krylov:
    """GMRES on the exact Jacobian, right-preconditioned by a smoothed-aggregation AMG V-cycle.

    The Jacobian is re-assembled (in place) every Newton step; the AMG hierarchy is rebuilt only
    when the Krylov iterations grow (the Jacobian has drifted from the one it was built on).
    """

    name = "krylov"
    restart = 30
    max_krylov = 300  # per Newton step

    def __init__(self, fb: ForceBalance, log=None):
        self.fb, self.log = fb, log
        self.J = None
        self.ml = None
        self.setups = 0
        self.base_its = None  # iterations per decade of the first solve with the current hierarchy
        self.rebuild = False

    def _build(self):
        import pyamg

        t = time.perf_counter()
        B = self.fb.near_null_space()
        rng = np.random.get_state()  # pyamg's spectral-radius estimates start from np.random.rand:
        np.random.seed(12345)         # seed them, so that the relaxed state is reproducible bit for bit
        try:
            self.ml = pyamg.smoothed_aggregation_solver(
                self.J, B=B, symmetry="hermitian", strength=("symmetric", {"theta": 0.0}),
                smooth=("jacobi", {"omega": 4.0 / 3.0}), improve_candidates=None,
                presmoother=("block_gauss_seidel", {"sweep": "forward"}),
                postsmoother=("block_gauss_seidel", {"sweep": "backward"}), max_coarse=500, keep=False)
        finally:
            np.random.set_state(rng)
        del B
        self.setups += 1
        self.base_its = None
        if self.log:
            self.log(f"relaxation: AMG hierarchy {len(self.ml.levels)} levels, operator complexity "
                     f"{self.ml.operator_complexity():.2f} ({time.perf_counter() - t:.1f} s)")

    def solve(self, ux, uy, rhs, eta):
        self.J = self.fb.jacobian_bsr(ux, uy, out=None if self.J is None else self.J.data)
        self.fb.diagonal_shift(self.J)
        if self.ml is None or self.rebuild:
            self.ml = None
            self._build()
            self.rebuild = False
        M = self.ml.aspreconditioner(cycle="V")
        count = [0]

        def cb(_):
            count[0] += 1

        restart = self.restart
        du, info = spla.gmres(self.J, rhs, rtol=eta, atol=0.0, restart=restart,
                              maxiter=max(1, self.max_krylov // restart), M=M,
                              callback=cb, callback_type="pr_norm")
        its = count[0]
        decades = max(-math.log10(max(eta, 1e-16)), 0.5)
        per = its / decades
        if self.base_its is None:
            self.base_its = per
        elif info != 0 or per > 2.0 * self.base_its + 2:
            self.rebuild = True  # the hierarchy is stale: rebuild it for the next Newton step
        return du, its

    def step_result(self, ratio: float) -> None:
        pass

    def fresh(self) -> bool:
        return True


def _forcing(eta_prev: float | None, ratio: float | None, floor: float, eta_max: float = 0.1,
             gamma: float = 0.9, alpha: float = 2.0) -> float:
    """Eisenstat–Walker choice 2 with the usual safeguard; never tighter than ``floor``."""
    if eta_prev is None or ratio is None:
        eta = eta_max
    else:
        eta = gamma * ratio ** alpha
        safe = gamma * eta_prev ** alpha
        if safe > 0.1:
            eta = max(eta, safe)
        eta = min(eta, eta_max)
    return float(min(max(eta, floor), eta_max))


def relax(params: ModelParameters, grid: Grid, phi: np.ndarray, ux: np.ndarray, uy: np.ndarray,
          boundaries: Boundaries, tol: float = 1e-8, max_iter: int = 50, stress_scale: float | None = None,
          log=None, *, solver: str = "auto") -> RelaxationReport:
    """Newton-relax (ux, uy) in place to ∇·P = 0 at interior nodes, φ fixed.

    Convergence: max|∇·P|·Δ / stress_scale ≤ tol, where stress_scale defaults
    to the largest |g_e P| of the initial state. ``solver``: "direct" (SuperLU),
    "krylov" (AMG-preconditioned GMRES, inexact Newton) or "auto" (direct below
    ``DIRECT_MAX_UNKNOWNS`` unknowns).
    """
    t_start = time.perf_counter()
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    fb = ForceBalance(params, grid, phi, boundaries)
    fb.complete(ux, uy)
    nyi, nxi = fb.ni
    h = grid.spacing
    if solver == "auto":
        solver = "direct" if fb.unknowns <= DIRECT_MAX_UNKNOWNS else "krylov"

    def norm(res):
        return float(max(np.abs(res[0]).max(), np.abs(res[1]).max()))

    if stress_scale is None:
        F = element_F(ux, uy, h)
        P = stress_on(fb.energy, F, params.j_min)
        stress_scale = float(max(np.abs(fb.g_e * p).max() for p in P)) or 1.0
        del F, P
    if not stress_scale > 1e-300:  # a vanishing load: measure the residual in units of μ
        stress_scale = 1.0
    res = fb.residual(ux, uy)
    hist = [norm(res) * h / stress_scale]
    lin = _Direct(fb) if solver == "direct" else _Krylov(fb, log)
    lin_its = []
    it = 0
    eta = None
    while hist[-1] > tol and it < max_iter:
        it += 1
        rhs = -np.stack([res[0], res[1]], axis=-1).reshape(-1)
        r2 = float(np.linalg.norm(rhs))
        # never ask the linear solve for more than the final tolerance needs (‖·‖∞ ≤ ‖·‖₂)
        floor = min(0.5 * tol * stress_scale / h / r2, 0.1) if r2 > 0 else 0.1
        # forcing from the decrease of ‖r‖∞ (what the stopping test measures; ‖r‖₂ falls faster)
        eta = _forcing(eta, hist[-1] / hist[-2] if len(hist) > 1 else None, floor)
        du, k = lin.solve(ux, uy, rhs, eta)
        del rhs
        lin_its.append(int(k))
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
        del du
        ux[...], uy[...] = tx, ty
        del tx, ty
        res = trial
        hist.append(norm(res) * h / stress_scale)
        if log:
            extra = f", {k} GMRES iterations, η = {eta:.1e}" if lin.name == "krylov" else ""
            log(f"relaxation: Newton iteration {it}: residual {hist[-1]:.3e} (step {step:g}{extra})")
        lin.step_result(hist[-1] / hist[-2])
        if step < 1e-3 and hist[-1] >= hist[-2]:
            break
    return RelaxationReport(hist[-1] <= tol, it, hist[-1], hist, stress_scale, solver=lin.name,
                            linear_iterations=lin_its, preconditioner_setups=lin.setups,
                            wall_s=time.perf_counter() - t_start, peak_rss_bytes=_peak_rss_bytes())
