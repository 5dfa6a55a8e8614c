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
  to mirror columns, where the one-sided ∂_x u = 0 rule is not a gradient,
  so CG/MINRES do not apply), right-preconditioned by a smoothed-aggregation
  AMG V-cycle (pyamg's parts) built on the 2×2-block (BSR) Jacobian with six
  near-null modes: the three rigid-body modes and the three hourglass modes
  of the scheme's averaged element gradient (see ``near_null_space``); the
  linear tolerance of each step, on ‖·‖∞ like the stopping test, follows the
  Eisenstat–Walker forcing rule, so that the early solves are loose. The
  hierarchy is built once and only its finest level follows the Jacobian.
  Memory and time grow ~linearly in n (10⁶ nodes: ~1 min, < 2 GB).

``"auto"`` (the default) picks the direct solver up to ``DIRECT_MAX_UNKNOWNS``
unknowns (``DIRECT_MAX_UNKNOWNS_LINEAR`` for the linear energy, solved by a
single factorisation) and the Krylov one above: the measured crossovers.

The Jacobian is assembled straight into a block-sparse (BSR, 2×2 blocks,
dofs interleaved 2·node + component) matrix whose pattern — the 3×3 node
stencil, less the blocks that vanish because every element the two nodes
share has g = 0 — is built once per relaxation; each probe's central
difference is scattered into the preallocated block array by a compiled
loop (≈ 0.4 kB per node in all, reused from one Newton step to the next).
On large grids r(u) itself is one compiled pass, bit for bit the NumPy
reference.
Both solvers add the same tiny diagonal shift (10⁻⁹·max|J_ii| on the
near-zero diagonal of fully broken nodes, whose rows and columns vanish;
10⁻¹²·max|J_ii| elsewhere).
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numba
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..kernels.common import MIRROR, Boundaries, Grid
from ..kernels.pointwise import pointwise_module, stress_on
from ..kernels.operators import corner_mean, divergence, element_F
from ..model import ModelParameters

#: "auto" uses SuperLU up to this many unknowns (2 per interior node), the AMG-preconditioned Krylov solver
#: above: the measured crossover for the neo-Hookean energy (10 Newton steps, 4 factorisations), …
DIRECT_MAX_UNKNOWNS = 50_000
#: … and for energies whose Jacobian does not depend on u (one Newton step, one factorisation).
DIRECT_MAX_UNKNOWNS_LINEAR = 300_000
LINEAR_ENERGIES = ("linear",)
SOLVERS = ("auto", "direct", "krylov")
#: above this many unknowns r(u) is evaluated by one compiled pass (identical bits, compiled once per process)
FUSED_MIN_UNKNOWNS = 100_000

# the 3×3 node stencil, block k = 3(dj + 1) + (di + 1); k = 4 is the diagonal
OFFSETS = tuple((dj, di) for dj in (-1, 0, 1) for di in (-1, 0, 1))
DIAG = 4


@numba.njit(cache=True)
def _scatter_probe(data, pos, rpx, rpy, rmx, rmy, two_h, comp, cj, ci):  # pragma: no cover - compiled
    """Write one colour probe's central difference (r₊ − r₋)/2h into the Jacobian blocks.

    Every row node m has exactly one stencil neighbour of the probed colour (cj, ci), at the
    offset (dj, di) with m + (dj, di) ≡ (cj, ci) mod 3; its block gets column ``comp``.
    """
    nyi, nxi = rpx.shape
    for y in range(nyi):
        dj = (cj - y + 1) % 3 - 1
        for x in range(nxi):
            di = (ci - x + 1) % 3 - 1
            p = pos[y, x, 3 * (dj + 1) + (di + 1)]
            if p >= 0:
                data[p, 0, comp] = (rpx[y, x] - rmx[y, x]) / two_h
                data[p, 1, comp] = (rpy[y, x] - rmy[y, x]) / two_h


def _peak_rss_bytes() -> int:
    """High-water mark of this process's resident set (bytes; 0 where unknown)."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return 0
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


class RelaxationNotConverged(RuntimeError):
    """The static relaxation stopped above its tolerance: the run must not start from that state.

    ``report`` is the ``RelaxationReport``; the message is one line naming the residual, the tolerance,
    the iterations and the keys to change (``setup.relax_max_iter``, ``setup.relax_tol``).
    """

    def __init__(self, report: "RelaxationReport", tol: float, max_iter: int):
        self.report, self.tol, self.max_iter = report, float(tol), int(max_iter)
        capped = report.iterations >= max_iter
        why = (f"the iteration cap setup.relax_max_iter = {max_iter} was reached" if capped else
               f"the Newton iteration stalled after {report.iterations} of setup.relax_max_iter = {max_iter}")
        super().__init__(
            f"static relaxation did not converge: residual {report.residual:.3e} > tolerance "
            f"setup.relax_tol = {tol:.3g} after {report.iterations} Newton iterations ({why}); "
            f"raise setup.relax_max_iter or loosen setup.relax_tol (≤ 1e-2), e.g. --set setup.relax_max_iter="
            f"{max(2 * max_iter, 50)}")

    def __reduce__(self):
        return (type(self), (self.report, self.tol, self.max_iter))


def check_converged(report: "RelaxationReport", tol: float, max_iter: int) -> None:
    """Raise ``RelaxationNotConverged`` unless ``report`` converged."""
    if not report.converged:
        raise RelaxationNotConverged(report, tol, max_iter)


class ForceBalance:
    """r(u) = ∇·P(u, φ) at interior nodes for fixed φ, and its sparse Jacobian."""

    def __init__(self, params: ModelParameters, grid: Grid, phi: np.ndarray, boundaries: Boundaries,
                 fused: bool = False):
        """``fused``: evaluate r with one compiled pass (same bits as the NumPy reference, ~4× faster
        on large grids, but compiled once per process — worth it only where r is evaluated often)."""
        self.params, self.grid, self.bcs = params, grid, boundaries
        g = params.physics.degradation.fn.py_func(np.asarray(phi, dtype=np.float64))[0]
        self.g_e = corner_mean(g)
        self.energy = params.physics.energy
        self.ni = (grid.ny - 2, grid.nx - 2)
        self._pattern = None
        self.fused = bool(fused)
        self._P = None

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
        if self.fused:
            if self._P is None:
                self._P = np.empty((4,) + self.g_e.shape)
            fx, fy = np.empty(self.ni), np.empty(self.ni)
            pointwise_module(self.energy.name).fused_force(ux, uy, self.g_e, float(self.grid.spacing),
                         float(self.params.j_min), self._P, fx, fy)
            return fx, fy
        F = element_F(ux, uy, self.grid.spacing)
        P = stress_on(self.energy, F, self.params.j_min)
        return divergence(*(self.g_e * p for p in P), self.grid.spacing)

    # -- the block pattern ---------------------------------------------------
    def pattern(self):
        """(indptr, indices, pos): BSR pattern of the Jacobian; ``pos`` (nyi, nxi, 9) int32 holds the
        block index of every row node's 9 stencil offsets, −1 where the block is absent."""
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
        for k, (dj, di) in enumerate(OFFSETS):
            p = pos_all[..., k]
            sel = p >= 0
            indices[p[sel]] = (node + (dj * nxi + di))[sel]
        pos = pos_all
        del keep, flat, node, sel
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
                    tgt[sl] = orig + h
                    self.complete(ux, uy)
                    rp = self.residual(ux, uy)
                    tgt[sl] = orig - h
                    self.complete(ux, uy)
                    rm = self.residual(ux, uy)
                    tgt[sl] = orig
                    self.complete(ux, uy)
                    _scatter_probe(data, pos, rp[0], rp[1], rm[0], rm[1], 2 * h, comp, cj, ci)
                    del rp, rm, orig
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
        d = J.data[pos[..., DIAG].reshape(-1)]  # (n_nodes, 2, 2) copies of the diagonal blocks
        diag = np.abs(np.stack([d[:, 0, 0], d[:, 1, 1]], axis=1))
        dmax = float(diag.max()) if diag.size else 0.0
        shift = np.where(diag < 1e-9 * dmax, dmax * 1e-9, 1e-12 * dmax)
        p = pos[..., DIAG].reshape(-1)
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


def _spectral_radius(A, dinv: np.ndarray, steps: int = 20) -> float:
    """ρ(D⁻¹A) by Lanczos on the similar matrix sgn(D)|D|^-½ A |D|^-½ (symmetric where A is).

    A deterministic start vector; ``steps`` three-term steps without reorthogonalisation (the
    largest Ritz value converges first). Replaces pyamg's restarted Arnoldi, which dominated
    the set-up time at 10⁶ nodes.
    """
    n = A.shape[0]
    d = np.sqrt(np.abs(dinv))
    sg = np.sign(dinv)
    v = np.random.default_rng(0).random(n) + 0.5
    v /= np.linalg.norm(v)
    v_prev = np.zeros(n)
    alphas, betas = [], []
    beta = 0.0
    for _ in range(min(steps, n)):
        w = sg * d * (A @ (d * v))
        alpha = float(w @ v)
        w -= alpha * v
        w -= beta * v_prev
        alphas.append(alpha)
        beta = float(np.linalg.norm(w))
        if beta < 1e-12 * abs(alpha) or not np.isfinite(beta):
            break
        betas.append(beta)
        v_prev, v = v, w / beta
    k = len(alphas)
    T = np.diag(alphas) + np.diag(betas[:k - 1], 1) + np.diag(betas[:k - 1], -1)
    return float(np.abs(np.linalg.eigvalsh(T)).max())


class _SAHierarchy:
    """Smoothed-aggregation AMG for the BSR Jacobian, built from pyamg's parts.

    As ``pyamg.smoothed_aggregation_solver`` (symmetric strength θ, standard aggregation,
    tentative prolongator fitted to the near-null space, one Jacobi step on it, Galerkin
    R = Pᵀ, forward/backward block Gauss–Seidel, pseudo-inverse on the coarsest level), but
    lean: a cheap deterministic ρ(D⁻¹A) (see ``_spectral_radius``), no candidate improvement,
    P kept as CSR with R its transposed view (no second copy), temporaries dropped level by
    level, and a plain V-cycle without pyamg's residual bookkeeping.
    """

    def __init__(self, A, B, theta: float = 0.0, omega: float = 4.0 / 3.0, max_coarse: int = 600,
                 max_levels: int = 12, rho_steps: int = 12):
        from pyamg.aggregation import fit_candidates, standard_aggregation
        from pyamg.multilevel import MultilevelSolver
        from pyamg.strength import symmetric_strength_of_connection

        levels = []
        lvl = MultilevelSolver.Level()
        lvl.A = A
        levels.append(lvl)
        while len(levels) < max_levels and A.shape[0] > max_coarse:
            C = symmetric_strength_of_connection(A, theta=theta)
            agg = standard_aggregation(C)[0]
            del C
            if agg.shape[1] * B.shape[1] >= A.shape[0]:  # no coarsening left
                break
            T, B = fit_candidates(agg, B)
            del agg
            diag = A.diagonal()
            dinv = np.zeros_like(diag)
            nz = diag != 0
            dinv[nz] = 1.0 / diag[nz]
            rho = _spectral_radius(A, dinv, rho_steps)
            # P = T − (ω/ρ) D⁻¹ A T, all in BSR (rows scaled block by block, in place)
            AT = A @ T
            bs = AT.blocksize[0]
            AT.data *= np.repeat(-(omega / rho) * dinv.reshape(-1, bs), np.diff(AT.indptr), axis=0)[:, :, None]
            del dinv, diag
            P = (AT + T).tobsr(blocksize=T.blocksize)
            del AT, T
            P.sort_indices()
            A = self._galerkin(A, P)
            # the V-cycle keeps P as CSR and uses its transposed (CSC) view as R: one copy, not two
            levels[-1].P = P.tocsr()
            del P
            levels[-1].R = levels[-1].P.T
            lvl = MultilevelSolver.Level()
            lvl.A = A
            levels.append(lvl)
        self.ml = MultilevelSolver(levels, coarse_solver="pinv")
        self._smoothers()

    @staticmethod
    def _galerkin(A, P):
        """Pᵀ A P in BSR, by block-row chunks of Pᵀ (bounds the temporary (Pᵀ A) chunk)."""
        if P.format != "bsr":
            P = P.tobsr()
        R = P.T.tobsr()
        R.sort_indices()
        nb = R.indptr.shape[0] - 1
        rb, cb = R.blocksize
        chunks = max(1, min(16, (R.nnz // 2_000_000) + 1))
        edges = np.linspace(0, nb, chunks + 1).astype(np.int64)
        datas, idxs, ptrs = [], [], [np.zeros(1, dtype=np.int64)]
        for b0, b1 in zip(edges[:-1], edges[1:]):
            s0, s1 = int(R.indptr[b0]), int(R.indptr[b1])
            Rc = sp.bsr_matrix((R.data[s0:s1], R.indices[s0:s1], R.indptr[b0:b1 + 1] - s0),
                               shape=((b1 - b0) * rb, R.shape[1]), copy=False)
            Ac = ((Rc @ A) @ P).tobsr(blocksize=(rb, P.blocksize[1]))
            Ac.sort_indices()
            datas.append(Ac.data)
            idxs.append(Ac.indices)
            ptrs.append(Ac.indptr[1:].astype(np.int64) + ptrs[-1][-1])
            del Rc, Ac
        del R
        return sp.bsr_matrix((np.concatenate(datas), np.concatenate(idxs), np.concatenate(ptrs)),
                             shape=(nb * rb, P.shape[1]))

    def _smoothers(self, levels=None):
        """Forward block Gauss–Seidel before, backward after (a symmetric pair), one block-diagonal
        inverse per level shared by both."""
        from pyamg.relaxation.smoothing import setup_block_gauss_seidel
        from pyamg.util.utils import get_block_diag

        for lv in self.ml.levels[:-1] if levels is None else levels:
            Dinv = get_block_diag(lv.A, blocksize=lv.A.blocksize[0], inv_flag=True)
            lv.presmoother = setup_block_gauss_seidel(lv, sweep="forward", Dinv=Dinv)
            lv.postsmoother = setup_block_gauss_seidel(lv, sweep="backward", Dinv=Dinv)

    def refresh_smoother(self, A) -> None:
        """New fine-level matrix: the finest operator and smoother replaced, coarse levels kept."""
        self.ml.levels[0].A = A
        self._smoothers(self.ml.levels[:1])

    def operator_complexity(self) -> float:
        return self.ml.operator_complexity()

    def precondition(self, b: np.ndarray) -> np.ndarray:
        """One V-cycle for A x = b from x = 0."""
        return self._cycle(0, b)

    def _cycle(self, k: int, b: np.ndarray) -> np.ndarray:
        lv = self.ml.levels
        if k == len(lv) - 1:
            return np.asarray(self.ml.coarse_solver(lv[k].A, b)).reshape(b.shape)
        L = lv[k]
        x = np.zeros_like(b)
        L.presmoother(L.A, x, b)
        xc = self._cycle(k + 1, L.R @ (b - L.A @ x))
        x += L.P @ xc
        del xc
        L.postsmoother(L.A, x, b)
        return x


def _gmres(A, b: np.ndarray, precond, rtol_inf: float, restart: int = 30, maxiter: int = 300):
    """Right-preconditioned restarted GMRES for A x = b from x = 0, stopped on the ∞-norm of
    the true linear residual: ‖b − A x‖∞ ≤ rtol_inf·‖b‖∞ (the norm of Newton's stopping test).

    Returns (x, iterations, converged). CGS2 orthogonalisation on a preallocated basis.
    """
    n = b.shape[0]
    x = np.zeros(n)
    target = rtol_inf * float(np.abs(b).max())
    r = b.copy()
    its = 0
    m = max(1, min(restart, maxiter))
    V = np.empty((m + 1, n))
    while True:
        beta = float(np.linalg.norm(r))
        if float(np.abs(r).max()) <= target or beta == 0.0:
            return x, its, True
        V[0] = r / beta
        H = np.zeros((m + 1, m))
        g = np.zeros(m + 1)
        g[0] = beta
        cs, sn = np.zeros(m), np.zeros(m)
        k_done = 0
        done = False
        for k in range(m):
            z = precond(V[k])
            w = A @ z
            del z
            for _ in range(2):  # CGS2
                hk = V[:k + 1] @ w
                w -= V[:k + 1].T @ hk
                H[:k + 1, k] += hk
            hn = float(np.linalg.norm(w))
            H[k + 1, k] = hn
            if hn > 0:
                V[k + 1] = w / hn
            del w
            for i in range(k):  # apply the previous rotations
                t = cs[i] * H[i, k] + sn[i] * H[i + 1, k]
                H[i + 1, k] = -sn[i] * H[i, k] + cs[i] * H[i + 1, k]
                H[i, k] = t
            den = math.hypot(H[k, k], H[k + 1, k])
            cs[k], sn[k] = (1.0, 0.0) if den == 0 else (H[k, k] / den, H[k + 1, k] / den)
            H[k, k] = den
            H[k + 1, k] = 0.0
            g[k + 1] = -sn[k] * g[k]
            g[k] = cs[k] * g[k]
            its += 1
            k_done = k + 1
            res2 = abs(g[k + 1])
            if res2 <= target or hn == 0.0:
                done = True
                break
            if res2 <= target * math.sqrt(n) or its >= maxiter:
                # the true residual is g_{k+1}·V_{k+1} Q e_{k+1}: check its ∞-norm
                q = np.zeros(k + 2)
                q[k + 1] = 1.0
                for i in range(k, -1, -1):
                    a, c = q[i], q[i + 1]
                    q[i] = cs[i] * a - sn[i] * c
                    q[i + 1] = sn[i] * a + cs[i] * c
                rk = V[:k + 2].T @ q
                if abs(g[k + 1]) * float(np.abs(rk).max()) <= target:
                    done = True
                    break
                del rk
            if its >= maxiter:
                break
        y = np.linalg.solve(np.triu(H[:k_done, :k_done]), g[:k_done]) if k_done else np.zeros(0)
        x += precond(V[:k_done].T @ y)
        if done:
            return x, its, True
        if its >= maxiter:
            r = b - A @ x
            return x, its, float(np.abs(r).max()) <= target
        r = b - A @ x


class _Krylov:
    """GMRES on the exact Jacobian, right-preconditioned by a smoothed-aggregation AMG V-cycle.

    The Jacobian is re-assembled (in place) every Newton step and replaces the finest level of
    the hierarchy (operator and smoother); the coarse levels are kept from the Jacobian they
    were built on, and rebuilt only when the Krylov iterations per decade grow.
    """

    name = "krylov"
    theta = 0.05  # strength threshold: detaches the weakly held nodes at the crack faces
    max_krylov = 400  # per Newton step

    def __init__(self, fb: ForceBalance, log=None):
        self.fb, self.log = fb, log
        self.J = None
        self.amg = None
        self.setups = 0
        self.base_its = None  # GMRES iterations per decade with a fresh hierarchy
        self.rebuild = False
        # restart length: 30, fewer where the basis would not fit in ~2 GB
        self.restart = int(max(10, min(30, 2.0e9 / (8.0 * fb.unknowns))))

    def _build(self):
        t = time.perf_counter()
        self.amg = None
        B = self.fb.near_null_space()
        self.amg = _SAHierarchy(self.J, B, theta=self.theta)
        del B
        self.setups += 1
        self.base_its = None
        if self.log:
            self.log(f"relaxation: AMG hierarchy {len(self.amg.ml.levels)} levels, operator complexity "
                     f"{self.amg.operator_complexity():.2f} ({time.perf_counter() - t:.1f} s)")

    def solve(self, ux, uy, rhs, eta):
        self.J = self.fb.jacobian_bsr(ux, uy, out=None if self.J is None else self.J.data)
        self.fb.diagonal_shift(self.J)
        if self.amg is None or self.rebuild:
            self._build()
            self.rebuild = False
        else:
            self.amg.refresh_smoother(self.J)
        du, its, ok = _gmres(self.J, rhs, self.amg.precondition, eta, restart=self.restart,
                             maxiter=self.max_krylov)
        per = its / max(-math.log10(max(eta, 1e-16)), 0.5)
        if self.base_its is None:
            self.base_its = per
        elif not ok or per > 1.5 * self.base_its + 2:
            self.rebuild = True  # the hierarchy has gone stale: rebuild it for the next Newton step
        return du, its

    def step_result(self, ratio: float) -> None:
        pass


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
    "krylov" (AMG-preconditioned GMRES, inexact Newton) or "auto" (direct up to
    ``DIRECT_MAX_UNKNOWNS`` unknowns, ``DIRECT_MAX_UNKNOWNS_LINEAR`` for the linear energy).
    """
    t_start = time.perf_counter()
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {SOLVERS}, got {solver!r}")
    unknowns = 2 * (grid.ny - 2) * (grid.nx - 2)
    if solver == "auto":
        cap = DIRECT_MAX_UNKNOWNS_LINEAR if params.energy in LINEAR_ENERGIES else DIRECT_MAX_UNKNOWNS
        solver = "direct" if unknowns <= cap else "krylov"
    fb = ForceBalance(params, grid, phi, boundaries, fused=unknowns > FUSED_MIN_UNKNOWNS)
    fb.complete(ux, uy)
    nyi, nxi = fb.ni
    h = grid.spacing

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
        # inexact Newton: the linear solve stops at ‖J du + r‖∞ ≤ η‖r‖∞ (the norm of the stopping
        # test), η by Eisenstat–Walker, never tighter than the final tolerance needs
        eta = _forcing(eta, hist[-1] / hist[-2] if len(hist) > 1 else None, 0.5 * tol / hist[-1])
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
