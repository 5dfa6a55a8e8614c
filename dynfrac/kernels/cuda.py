"""CUDA backend: the scheme of ``reference`` as two numba-cuda kernels per step.

The state lives on the device for a whole ``step(state, nsteps)`` call: it is
uploaded once at entry, advanced ``nsteps`` times without any host transfer,
and downloaded once at exit. One step is two kernel launches (the launch
boundary is the grid-wide synchronisation the scheme needs between the two
force evaluations):

* ``pass1``: F and e of every element from u_n, the φ update (forward Euler
  + irreversibility), g(φ_{n+1}) averaged on elements, the first force
  ∇·P(u_n, φ_{n+1}), a_n (stored in place of a_{n−1}), u_{n+1} and the
  velocity's partial Beeman sum, and the block's share of the energy the φ update released
  (``reference.booked_dissipation``, exact at frozen u and momentum);
* with ``phi_substeps`` = k > 1, before pass 1: the row minima of φ_n, the damaged band
  (``reference.phi_band``, found on the device), e at the band's nodes and k sub-step launches of
  φ on it (u_n, v_n frozen); pass 1 then takes φ_{n+1} of the band's rows from the sub-steps (and books
  their released energy with the rest: the sub-steps' exact changes telescope);
* ``pass2``: the second force ∇·P(u_{n+1}, φ_{n+1}) and v_{n+1}.

Layout: one thread per interior node, 2-D blocks of ``block = (bx, by)``
threads (x along the contiguous i axis). Each block stages its tile plus a
halo in shared memory (u_n and φ_n with a 2-node halo, element energies,
φ_{n+1}/g(φ_{n+1}) with a 1-node halo, element stresses), so every element
quantity is computed once per block instead of once per neighbouring node.
The arithmetic is float64 whatever the storage precision (as in the CPU
backend); values are rounded to the storage dtype exactly where the
reference rounds them (φ_{n+1}, u_{n+1}, v and a when stored).

Device memory: φ, u_x, u_y, v_x, v_y as one (5, ny, nx) array, twice (the two
buffers alternate between steps; rows 0 and ny−1 and 'fixed' columns are
identical in both and never written), a_x, a_y as one (2, ny, nx) array
updated in place, η per column, the step constants as a small float64 array
(so a launch has eight arguments), and one float64 partial sum of the released energy per
block, accumulated over the steps of a call (deterministic, no atomics) and
summed on the host at exit.

The pointwise physics is the ``@numba.njit`` scalar functions of
``dynfrac.model`` and the point operators of ``dynfrac.kernels.stencil``,
called from the kernels (numba-cuda compiles them for the CUDA target). The
kernels live in ``cuda_kernels.py``, a template that ``dynfrac.kernels.cache``
binds per (energy, degradation, kinetic, block, dtype) in a generated module
compiled with ``cache=True``: numba-cuda keeps the machine code on disk and a
later process loads it.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from ..model import ModelParameters
from . import BackendUnavailable
from .cache import kernel_module
from .common import Boundaries, Grid, State, StepperBase

try:  # the simulator must be chosen (NUMBA_ENABLE_CUDASIM=1) before this import
    from numba import cuda  # device arrays and availability (the kernels are in cuda_kernels.py)
    _IMPORT_ERROR: Exception | None = None
except Exception as exc:  # pragma: no cover - depends on the installation
    cuda = None
    _IMPORT_ERROR = exc

DEFAULT_BLOCK = (32, 8)
NODE_FIELDS = ("phi", "ux", "uy", "vx", "vy")  # the double-buffered (5, ny, nx) array, in this order

_SHARED_LIMIT = 48 * 1024  # static shared memory per block


def shared_bytes(block) -> int:
    """Static shared memory of pass 1 (the larger kernel) for a block shape, in bytes (float64 staging)."""
    bx, by = int(block[0]), int(block[1])
    return 8 * (3 * (by + 4) * (bx + 4) + 4 * (by + 2) * (bx + 2) + (by + 3) * (bx + 3) + 4 * (by + 1) * (bx + 1)
                + bx * by)


def check_block(block) -> tuple[int, int]:
    """Validate a (bx, by) block shape; return it as ints."""
    try:
        bx, by = int(block[0]), int(block[1])
    except (TypeError, ValueError, IndexError):
        raise ValueError(f"cuda block: expected (bx, by), got {block!r}") from None
    nt = bx * by
    if bx < 1 or by < 1 or nt > 1024 or nt & (nt - 1):
        raise ValueError(f"cuda block: bx·by must be a power of two ≤ 1024, got {bx}×{by}")
    if shared_bytes((bx, by)) > _SHARED_LIMIT:
        raise ValueError(f"cuda block: {bx}×{by} needs {shared_bytes((bx, by))} B of shared memory "
                         f"(limit {_SHARED_LIMIT}); use a smaller block, e.g. 32×8")
    return bx, by


def simulator_enabled() -> bool:
    """True when numba-cuda runs its CPU simulator (NUMBA_ENABLE_CUDASIM=1 before import)."""
    if cuda is None:
        return False
    try:
        from numba.cuda import config as _cfg
    except ImportError:  # pragma: no cover - older layouts
        from numba import config as _cfg
    return bool(getattr(_cfg, "ENABLE_CUDASIM", 0))


def ensure_available() -> None:
    """Raise BackendUnavailable (one line, no chained traceback) unless a GPU or the simulator is usable."""
    if cuda is None:
        raise BackendUnavailable(f"backend 'cuda' is unavailable: numba-cuda cannot be imported ({_IMPORT_ERROR})")
    if simulator_enabled():
        return
    try:
        ok = bool(cuda.is_available())
    except Exception:  # pragma: no cover - driver-dependent
        ok = False
    if not ok:
        raise BackendUnavailable(
            "backend 'cuda' is unavailable: no CUDA GPU or driver found (numba.cuda.is_available() is False; "
            "set NUMBA_ENABLE_CUDASIM=1 before importing numba.cuda for the simulator)"
        )


def check_state(s: State, shape: tuple[int, int]) -> np.dtype:
    """The storage dtype of ``s`` (float32 or float64; TypeError otherwise); ValueError unless every field has
    ``shape`` and that dtype."""
    dtype = np.dtype(s.dtype)
    if dtype not in (np.float32, np.float64):
        raise TypeError(f"cuda backend: state dtype must be float32 or float64, got {dtype}")
    for k in NODE_FIELDS + ("ax", "ay"):
        a = getattr(s, k)
        if a.shape != shape or a.dtype != dtype:
            raise ValueError(f"state.{k}: expected {shape} {dtype}, got {a.shape} {a.dtype}")
    return dtype


class DeviceDamping:
    """The ``damping`` property of a cuda stepper: η per column, shape (nx,), kept on the host in ``_damping`` and
    on the device in ``_d_eta`` (uploaded on first set, copied into on every later set: the run loop moves the
    band every tick)."""

    _d_eta = None

    @property
    def damping(self) -> np.ndarray:
        return self._damping

    @damping.setter
    def damping(self, damping) -> None:
        d = np.ascontiguousarray(damping, dtype=np.float64)
        if d.shape != (self.grid.nx,):
            raise ValueError(f"damping: expected shape ({self.grid.nx},), got {d.shape}")
        self._damping = d
        if self._d_eta is None:
            self._d_eta = cuda.to_device(d)
        else:
            self._d_eta.copy_to_device(d)


# ---------------------------------------------------------------------------
# kernels
# ---------------------------------------------------------------------------
def get_kernels(params: ModelParameters, dtype, block=DEFAULT_BLOCK):
    """The (pass1, pass2, (rowmin, find_band, prepare, substep)) kernels for params' physics, storage dtype
    and block shape: ``cuda_kernels`` bound by ``dynfrac.kernels.cache`` (compiled once per machine)."""
    bx, by = check_block(block)
    mod = kernel_module("cuda_kernels", energy=params.energy, degradation=params.degradation,
                        kinetic=params.kinetic,
                        constants={"BX": bx, "BY": by, "STORE": np.dtype(dtype).name})
    return mod.pass1, mod.pass2, (mod.rowmin, mod.find_band, mod.prepare, mod.substep)


# ---------------------------------------------------------------------------
# stepper
# ---------------------------------------------------------------------------
class DeviceState:
    """A State resident on the device: two (5, ny, nx) node buffers, a (2, ny, nx) acceleration array.

    ``cur`` indexes the buffer holding the current φ, u, v; ``part`` the per-block sums of the released energy since upload.
    """

    def __init__(self, bufs, acc, part, dtype, step, dissipated, sub=None):
        self.bufs, self.acc, self.part = bufs, acc, part
        # φ sub-step work arrays: (rmin, band, enode, a, b), or dummies when phi_substeps = 1
        self.sub = sub
        self.cur = 0
        self.dtype = np.dtype(dtype)
        self.step = step
        self.dissipated = dissipated  # host value at upload; the device part is added at download


class CudaStepper(DeviceDamping, StepperBase):
    """Advance a ``State`` on a CUDA GPU (same arguments as ReferenceStepper/CpuStepper).

    Extra keyword: ``block`` = (bx, by) threads per block (bx·by a power of two; default 32 × 8).
    ``step(state, nsteps)`` uploads once, runs all steps on the device, downloads once;
    ``upload``/``advance``/``download`` expose the three parts (e.g. for timing).
    """

    name = "cuda"

    def __init__(self, params: ModelParameters, grid: Grid, dt: float, boundaries: Boundaries | None = None,
                 damping: np.ndarray | None = None, check_stability: bool = True, block=DEFAULT_BLOCK,
                 phi_substeps: int = 1):
        ensure_available()
        self._init_common(params, grid, dt, boundaries, check_stability, phi_substeps)
        self.block = check_block(block)
        self.damping = np.zeros(grid.nx) if damping is None else damping  # (uploads it: DeviceDamping)
        self.griddim = (math.ceil((grid.nx - 2) / self.block[0]), math.ceil((grid.ny - 2) / self.block[1]))
        self.nblocks = self.griddim[0] * self.griddim[1]
        cst = self.const.array(self.boundaries)
        self._sim = simulator_enabled()
        self._d_cst = cuda.to_device(cst)
        self._launch: dict = {}

    # -- device residency ----------------------------------------------------
    def _check(self, s: State) -> np.dtype:
        return check_state(s, self.grid.shape)

    def upload(self, s: State) -> DeviceState:
        """Copy ``s`` to the device (one host→device transfer per array kind)."""
        dtype = self._check(s)
        host = np.stack([getattr(s, k) for k in NODE_FIELDS])
        b0 = cuda.to_device(host)
        b1 = cuda.device_array_like(b0)
        b1.copy_to_device(b0)  # device→device: held rows/columns identical in both buffers
        acc = cuda.to_device(np.stack([s.ax, s.ay]))
        part = cuda.to_device(np.zeros(self.nblocks, dtype=np.float64))
        ny, nx = self.grid.shape
        if self.phi_substeps > 1:
            sub = (cuda.device_array(ny, np.float64), cuda.to_device(np.zeros(3, np.int64)),
                   cuda.device_array((ny, nx), np.float64), cuda.to_device(np.ones((ny, nx), dtype)),
                   cuda.to_device(np.ones((ny, nx), dtype)))
        else:
            sub = (None, cuda.to_device(np.zeros(3, np.int64)), None, cuda.to_device(np.ones((1, 1), dtype)), None)
        return DeviceState([b0, b1], acc, part, dtype, s.step, s.dissipated, sub)

    def _launchers(self, ds: DeviceState):
        key = ds.dtype.str
        L = self._launch.get(key)
        if L is None:
            k1, k2, ks = get_kernels(self.params, ds.dtype, self.block)
            b0, b1 = ds.bufs
            a1 = (b0, b1, ds.acc, self._d_eta, self._d_cst, ds.part, ds.sub[1], ds.sub[3])
            a2 = (b1, self._d_cst)
            if not self._sim:
                try:  # compile once for these argument types; launches then skip type dispatch
                    k1, k2 = k1.specialize(*a1), k2.specialize(*a2)
                except Exception:  # pragma: no cover - fall back to the plain dispatcher
                    pass
                with warnings.catch_warnings():  # small grids: the low-occupancy warning is expected
                    warnings.simplefilter("ignore")
                    k1, k2 = k1[self.griddim, self.block], k2[self.griddim, self.block]
            L = (k1, k2, ks)
            self._launch[key] = L
        return L

    def advance(self, ds: DeviceState, nsteps: int = 1) -> DeviceState:
        """Advance the device state ``nsteps`` steps; asynchronous (no host transfer, no sync)."""
        k1, k2, (krow, kband, kprep, ksub) = self._launchers(ds)
        acc, eta, cst, part = ds.acc, self._d_eta, self._d_cst, ds.part
        g, b = self.griddim, self.block
        rmin, band, enode, wa, wb = ds.sub
        k = self.phi_substeps
        ny, nx = self.grid.shape
        g1 = (math.ceil(ny / 128),)
        gn = (math.ceil(nx / 16), math.ceil(ny / 16))
        chidt = self.const.chi * self.const.dt / k
        for _ in range(int(nsteps)):
            s0, s1 = ds.bufs[ds.cur], ds.bufs[1 - ds.cur]
            sub = wa
            if k > 1:  # φ sub-steps on the damaged band, decided on the device
                krow[g1, (128,)](s0, rmin)
                kband[(1,), (1,)](rmin, band)
                kprep[gn, (16, 16)](s0, cst, band, enode, wa, wb)
                src, dst = wa, wb
                for _ in range(k):
                    ksub[gn, (16, 16)](src, dst, s0, enode, cst, band, chidt)
                    src, dst = dst, src
                sub = src
            if self._sim:  # the simulator's kernel objects hold one launch configuration at a time
                k1[g, b](s0, s1, acc, eta, cst, part, band, sub)
                k2[g, b](s1, cst)
            else:
                k1(s0, s1, acc, eta, cst, part, band, sub)
                k2(s1, cst)
            ds.cur = 1 - ds.cur
            ds.step += 1
        return ds

    def download(self, ds: DeviceState, s: State) -> State:
        """Copy the device state back into ``s``'s arrays (in place) and update step and dissipated."""
        host = ds.bufs[ds.cur].copy_to_host()
        a = ds.acc.copy_to_host()
        red = ds.part.copy_to_host()
        for n, k in enumerate(NODE_FIELDS):
            getattr(s, k)[...] = host[n]
        s.ax[...] = a[0]
        s.ay[...] = a[1]
        c = self.const
        s.step = ds.step
        booked = float(np.sum(red))
        s.dissipated = ds.dissipated + booked * c.spacing * c.spacing
        return s

    def step(self, s: State, nsteps: int = 1) -> State:
        if nsteps <= 0:
            return s
        ds = self.upload(s)
        self.advance(ds, nsteps)
        return self.download(ds, s)
