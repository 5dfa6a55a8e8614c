"""CPU backend: the scheme of ``reference`` as fused, parallel Numba loops.

The work of a step is one sweep over the grid, parallel over blocks of rows.
The sweep that starts step n+1 also finishes step n: both force evaluations
it needs, ∇·(g_e(φ_{n+1}) P⁰(u_{n+1})) (step n's second force) and
∇·(g_e(φ_{n+2}) P⁰(u_{n+1})) (step n+1's first force), use the same
undegraded stress P⁰ = ∂e/∂F(u_{n+1}), so F, e and P⁰ of every element are
evaluated once per step (the unfused scheme needs them twice). Walking its
rows upwards, a block, at row k,

1. evaluates F, e and P⁰ of element row k from u_{n+1}, stored as
   Q± = P_·x ± P_·y (then a node's divergence is four products), together
   with g and 5Δt/12f of φ_{n+1} on node row k+1 and g_e of element row k;
2. completes v_{n+1} on node row k: the partial Beeman sum left by the
   previous sweep plus 5Δt/12 · ∇·(g_e(φ_{n+1}) P⁰)/f(φ_{n+1}), and the
   Kelvin damping term η∇²v_{n+1} of node row k−1 (only on the columns
   where η ≠ 0);
3. updates φ on node row k (forward Euler + irreversibility), evaluates g,
   1/f and the mass-rate term of φ_{n+2} there, and g_e(φ_{n+2}) of element
   row k−1;
4. on node row k−1: the first force, a_{n+1}, u_{n+2} and the partial Beeman
   sum of v_{n+2} (v_{n+1} + (5(ã − ∇·P_{n+2}/f) + 8a_{n+1} − a_n)Δt/12).

With k > 1 φ sub-steps on the damaged band (``reference.phi_band``), the
sweep takes them itself: at row k it takes sub-step s of node row k − s + 1
(from sub-step s − 1 of rows k − s … k − s + 2, kept in rings of three rows
per sub-step, with e and v_c of the row still in their rings), so stages 3
and 4 run L = k − 1 rows behind stages 1 and 2; the rings of Q, e and v_c are
L rows deeper. A block whose lower edge the band crosses starts up to L rows
early, and each block evaluates the band's rows up to L above its upper edge
(its halo grows by L rows only where the band is). No separate pass over the
band, no extra launch: the band's extra cost is the k − 1 sub-steps' own
arithmetic on rows already in cache.

Each stage is one loop over a row, vectorised by LLVM (no branches but
selects). Row quantities live in small per-block ring buffers of whole rows
(padded so that rows do not share L1 sets), in the storage precision, so each
element and node is evaluated once plus a halo of one to two rows at each
block edge; halos are recomputed identically by both neighbours, hence
results are bitwise independent of the number of blocks. The dissipation is
summed per row (in an order fixed by the row length) and the rows in a fixed
order. ``step(state, nsteps)`` runs nsteps sweeps — the first has no second
force to finish (v_n is complete on entry) — and one lighter sweep
(``_finish``) that completes v_{n+nsteps} in place, so that any split of the
steps into calls gives bitwise the same states.

Intact rows. Where φ_c = 1 on a node row and on both its neighbours (most of a strip: every row off
the crack's band), g, 1/f and g_e there are those of φ = 1, and φ_{c+1} = 1 exactly wherever the φ rate
cannot be negative — always for KKL (g′(1) = w′(1) = f′(1) = 0), and for the modified set where
e ≤ e_c/4 on the row's elements (checked per row). The sweep then writes these constants instead of
evaluating the degradation, the φ update, the released energy and (KKL) e per node: the same bits as the
full evaluation (``intact_rows=False``; ``tests/kernels/test_intact_rows.py``), 1.2–1.5× less time per
node-step on the benchmark strip (``benchmarks/RESULTS.md``).

φ is double-buffered (the state's φ array is swapped with one spare every
sweep); u, v and a are updated in place. In place, a block must not overwrite
u_c, v_c of a row its neighbour still reads: each block reads up to L + 2 rows
beyond its edges, so the first force writes the L + 2 rows at each block edge
to per-block rows (``dfr``) that a second parallel loop copies into place
once every block is done; the other rows are written directly, with no
write-allocate traffic of fresh arrays (1.07–1.11× on the 1024² benchmark,
``benchmarks/RESULTS.md``) and 32 B/node less memory.
Arithmetic is float64 whatever the storage precision; the state is rounded
to it where the reference rounds it (φ_{n+1}, u_{n+1}, v_{n+1}, a_n) and so,
in float32, are the partial Beeman sum of v kept between sweeps and the
ring-buffer intermediates (e, P⁰, g, 1/f, …: their rounding is far below that
of the stored fields they derive from; float32 results stay as close to the
float64 reference as the reference's own float32 results are).

The loops live in ``cpu_kernels.py``, a template that calls the pointwise
physics of ``dynfrac.model`` as module globals; ``dynfrac.kernels.cache``
binds them per physics combination in a generated copy compiled with
``cache=True``, so the machine code is built once per machine and loaded by
every later process. The model functions are recompiled from their Python
source with NumPy's error model (no ZeroDivisionError checks, whose early
exits keep LLVM from vectorising the loops that call them) and inlined; the
arithmetic, and so every result, is that of the reference.

Memory: 8 fields per node (64 B/node in float64: the 7 state fields and the
spare φ) plus 38 + 10 L padded rows per block (``scratch_rows``) and 8(L + 2)
deferred rows per block.
"""
from __future__ import annotations

import numba
import numpy as np

from ..model import ModelParameters
from .cache import kernel_module
from .common import Boundaries, Grid, State, StepperBase
from .cpu_kernels import scratch_rows

def _nonzero_spans(eta: np.ndarray) -> np.ndarray:
    """Column spans [a, b) of interior columns (1 … nx−2) where η ≠ 0, shape (m, 2)."""
    nz = np.zeros(eta.shape[0] + 1, dtype=bool)
    nz[1:-2] = eta[1:-1] != 0.0
    edges = np.flatnonzero(np.diff(np.concatenate(([False], nz)).astype(np.int8)))
    return np.ascontiguousarray(edges.reshape(-1, 2), dtype=np.int64)


def _row_stride(nx: int, itemsize: int) -> int:
    """Scratch row length (elements): ≥ nx and an odd number of 64-byte cache lines, so that
    the rows of a block do not all fall in the same L1 cache sets."""
    per_line = 64 // itemsize
    lines = -(-nx // per_line)
    if lines % 2 == 0:
        lines += 1
    return lines * per_line


def default_blocks(ny: int, lag: int = 0) -> int:
    """Row blocks per sweep: a few per thread, each at least 16 rows and 4 sub-step lags (a block whose
    edge the band crosses re-evaluates up to ``lag`` rows beyond it)."""
    t = numba.get_num_threads()
    return max(1, min(2 * t, (ny - 2) // max(16, 4 * lag)))


class CpuStepper(StepperBase):
    """Advance a ``State`` with the fused Numba kernels (same arguments as ReferenceStepper)."""

    name = "cpu"

    def __init__(self, params: ModelParameters, grid: Grid, dt: float, boundaries: Boundaries | None = None,
                 damping: np.ndarray | None = None, check_stability: bool = True, nblocks: int | None = None,
                 phi_substeps: int = 1, intact_rows: bool = True):
        self._init_common(params, grid, dt, boundaries, check_stability, phi_substeps)
        #: take the φ = 1 constants on intact rows (``cpu_kernels._intact_phi_row``): the same bits, less
        #: arithmetic; ``False`` evaluates every row in full (for tests and comparisons)
        self.intact_rows = bool(intact_rows)
        self._cst = self.const.array(self.boundaries)  # the kernels' scalars, one array
        # the kernels of this physics combination, compiled once per machine (dynfrac.kernels.cache)
        self.kernels = kernel_module("cpu_kernels", energy=params.energy, degradation=params.degradation,
                                     kinetic=params.kinetic)
        self.damping = np.zeros(grid.nx) if damping is None else damping
        self.nblocks = nblocks or default_blocks(grid.ny, self.phi_substeps - 1)
        self._spare: dict | None = None
        self._scratch: tuple | None = None

    @property
    def damping(self) -> np.ndarray:
        return self._damping

    @damping.setter
    def damping(self, damping) -> None:
        """Set η per column (the run loop moves the damping band with the tip and the treadmill
        every tick); ``step`` derives η/Δ² and the nonzero spans from it on every call, so
        changing the array in place works as well."""
        self._damping = np.ascontiguousarray(damping, dtype=np.float64)

    def _damping_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """η/Δ² per column (the damping force's prefactor) and the column spans where η ≠ 0."""
        h = self.grid.spacing
        return self._damping / (h * h), _nonzero_spans(self._damping)

    def _buffers(self, s: State):
        if self._spare is None or self._spare["phi"].dtype != s.dtype or self._spare["phi"].shape != s.phi.shape:
            # φ_{c+1} goes to a spare array (the sweep reads φ_c and φ_{c+1} of the rows around it); u and v are
            # updated in place, with the rows at the block edges deferred (``_sweep``'s ``dfr``)
            self._spare = {"phi": np.empty_like(s.phi),
                           "dfr": np.zeros((self.nblocks, 4, 2 * (self.phi_substeps + 1), s.phi.shape[1]), s.dtype)}
        nx, ny = s.phi.shape[1], s.phi.shape[0]
        if (self._scratch is None or self._scratch[1].dtype != s.dtype
                or self._scratch[0].shape[2] != _row_stride(nx, s.dtype.itemsize)
                or self._scratch[2].shape[0] != ny):
            w = _row_stride(nx, s.dtype.itemsize)
            nr, nrs = scratch_rows(self.phi_substeps - 1)
            self._scratch = (np.zeros((self.nblocks, nr, w), s.dtype), np.zeros((self.nblocks, nrs, w), s.dtype),
                             np.zeros(ny))
            self._fast = np.zeros(ny, np.int8)
        return self._spare, self._scratch

    @property
    def intact_rows_taken(self) -> int:
        """Interior node rows whose φ update took the intact-row constants in the last sweep."""
        return int(self._fast[1:-1].sum()) if self._scratch is not None else 0

    def allocated_bytes(self) -> int:
        """Bytes held by the stepper itself (spare buffers and scratch), excluding the state."""
        n = 0
        if self._spare is not None:
            n += sum(a.nbytes for a in self._spare.values())
        if self._scratch is not None:
            n += sum(a.nbytes for a in self._scratch)
        return n + 2 * self.damping.nbytes  # η and, during a step, η/Δ²

    def _swap(self, s: State, sp: dict) -> None:
        sp["phi"], s.phi = s.phi, sp["phi"]

    def step(self, s: State, nsteps: int = 1) -> State:
        """Advance ``s`` by ``nsteps`` steps in place (u, v and a are updated in their arrays; the φ array
        is swapped with the stepper's spare one each step); returns ``s``."""
        if nsteps <= 0:
            return s
        if s.phi.shape != (self.grid.ny, self.grid.nx):
            raise ValueError(f"state shape {s.phi.shape} does not match the grid {self.grid.shape}")
        c = self.const
        k_ = self.kernels
        sp, (scr, scr_s, red) = self._buffers(s)
        h2 = c.spacing * c.spacing
        etas, spans = self._damping_terms()
        ny, nx = s.phi.shape
        rmin = np.min(s.phi, axis=1).astype(np.float64)  # then kept up to date by the sweeps
        done = 0
        try:
            for n in range(nsteps):
                k_._sweep(s.phi, s.ux, s.uy, s.vx, s.vy, s.ax, s.ay, sp["phi"], etas, spans, self._cst, n > 0,
                          self.nblocks, scr, scr_s, red, self.phi_substeps, rmin, self.phi_substeps > 1,
                          self.intact_rows, self._fast, sp["dfr"])
                self._swap(s, sp)
                s.dissipated += float(red.sum()) * h2
                s.step += 1
                done += 1
        finally:
            if done:  # v of the last step taken is still the partial Beeman sum: complete it
                k_._finish(s.phi, s.ux, s.uy, s.vx, s.vy, self._cst, self.nblocks, scr)
        return s
