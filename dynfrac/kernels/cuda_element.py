"""CUDA backend with the element-consistent mass (``model.mass = "element"``): the passes of
``dynfrac.kernels.cpu_element`` as numba-cuda kernels (``cuda_element_kernels``), the state resident on the
device for a whole ``step(state, nsteps)`` call (one upload, one download, no host transfer between steps).

One step launches, in order: the elements' e and P⁰ of u_n; g(φ_n) and f_n; e at the nodes and the φ drive's
|v|²; with φ sub-steps, the row minima and the damaged band (found on the device); the φ step, its left/right
columns, and the band's k sub-steps; g(φ_{n+1}) and f_{n+1}; the booking (one thread per row) and its sum
(one thread); the first force and u_{n+1}; P⁰(u_{n+1}); the second force, v_{n+1} and a_n — each launch
boundary being the grid-wide synchronisation the next stage needs. Node kernels run on ``block`` = (bx, by)
threads (x along the contiguous axis), row kernels on 128. Every value is the reference's to round-off
(``tests/kernels/test_cuda_element_sim.py``, under numba-cuda's simulator).

Device memory: the state's 7 fields, a second buffer of φ, u, v (swapped every step; their held rows and
'fixed' columns are identical in both and never written), 2 φ sub-step arrays in the state's precision, and
float64 work arrays (8 node arrays, e and P⁰ on the elements): ≈ 200 B/node in float64.
"""
from __future__ import annotations

import math

import numpy as np

from ..model import ModelParameters
from .cache import kernel_module
from .common import MIRROR, Boundaries, Grid, State, StepperBase
from .cuda import (
    DEFAULT_BLOCK,
    NODE_FIELDS,
    DeviceDamping,
    check_block,
    check_state,
    cuda,
    ensure_available,
    simulator_enabled,
)

_WORK = ("G0", "G1", "F0", "F1", "EN", "V2D", "ANX", "ANY")
ROW_THREADS = 128


class CudaElementStepper(DeviceDamping, StepperBase):
    """Advance a ``State`` on a CUDA GPU with the element mass (same arguments as ``CudaStepper``; ``params.mass``
    must be 'element')."""

    name = "cuda"

    def __init__(self, params: ModelParameters, grid: Grid, dt: float, boundaries: Boundaries | None = None,
                 damping: np.ndarray | None = None, check_stability: bool = True, block=DEFAULT_BLOCK,
                 phi_substeps: int = 1):
        if params.mass != "element":
            raise ValueError(f"CudaElementStepper: model.mass must be 'element', got {params.mass!r}")
        ensure_available()
        self._init_common(params, grid, dt, boundaries, check_stability, phi_substeps)
        self.block = check_block(block)
        self.kernels = kernel_module("cuda_element_kernels", energy=params.energy, degradation=params.degradation,
                                     kinetic=params.kinetic)
        self._sim = simulator_enabled()
        self._work: dict | None = None
        self.damping = np.zeros(grid.nx) if damping is None else damping
        bx, by = self.block
        self._gn = (math.ceil(grid.nx / bx), math.ceil(grid.ny / by))  # node (and element) launches
        self._gr = (math.ceil(grid.ny / ROW_THREADS),)  # row launches

    def step(self, s: State, nsteps: int = 1) -> State:
        """Advance ``s`` by ``nsteps`` steps (one upload, ``nsteps`` steps on the device, one download into ``s``'s
        own arrays); returns ``s``."""
        if nsteps <= 0:
            return s
        check_state(s, self.grid.shape)
        d = {k: cuda.to_device(getattr(s, k)) for k in NODE_FIELDS + ("ax", "ay")}
        nxt = {k: cuda.to_device(getattr(s, k)) for k in NODE_FIELDS}  # held rows/columns identical in both
        w = self._buffers(s)
        w["total"].copy_to_device(np.zeros(1))
        for _ in range(int(nsteps)):
            self._one(d, nxt, w)
            for k in NODE_FIELDS:
                d[k], nxt[k] = nxt[k], d[k]
        for k in NODE_FIELDS + ("ax", "ay"):
            getattr(s, k)[...] = d[k].copy_to_host()
        s.dissipated += float(w["total"].copy_to_host()[0])
        s.step += int(nsteps)
        return s

    def _buffers(self, s: State) -> dict:
        """The device work arrays, allocated on the first call and kept (again when the state's dtype changes): every
        entry is written by a step before it is read, but ``total``, which ``step`` zeroes."""
        if self._work is None or self._work["a"].dtype != s.phi.dtype:
            ny, nx = self.grid.shape
            w = {k: cuda.to_device(np.zeros((ny, nx))) for k in _WORK}
            w["E"] = cuda.to_device(np.zeros((ny - 1, nx - 1)))
            w["P"] = cuda.to_device(np.zeros((4, ny - 1, nx - 1)))
            w["red"] = cuda.to_device(np.zeros((ny, 2)))
            w["rmin"] = cuda.to_device(np.ones(ny))
            w["band"] = cuda.to_device(np.zeros(3, np.int64))
            w["total"] = cuda.to_device(np.zeros(1))
            w["a"] = cuda.to_device(s.phi)  # the φ sub-steps' pair (band rows loaded by ``band_load``)
            w["b"] = cuda.to_device(s.phi)
            self._work = w
        return self._work

    def _one(self, d: dict, n: dict, w: dict) -> None:
        K, c, h, dt = self.kernels, self.const, self.grid.spacing, self.dt
        gn, b, gr, r = self._gn, self.block, self._gr, (ROW_THREADS,)
        inv, ih2 = 0.5 / h, 1.0 / (h * h)
        ml, mr = (int(code == MIRROR) for code in self.boundaries.codes)
        k = self.phi_substeps
        P, eta, band = w["P"], self._d_eta, w["band"]
        # F, e, P⁰ of u_n; g and f_n of φ_n; e at the nodes and the φ drive's |v|²
        K.elements[gn, b](d["ux"], d["uy"], inv, c.j_min, True, w["E"], P)
        K.degradation[gn, b](d["phi"], w["G0"])
        K.node_mass[gn, b](w["G0"], c.g_delta, w["F0"])
        K.drive[gn, b](d["vx"], d["vy"], w["E"], w["EN"], w["V2D"])
        # φ_{n+1}: one step (κ∇²φ only on the damaged band when sub-stepping), then the band's k sub-steps
        if k > 1:
            K.row_minima[gr, r](d["phi"], w["rmin"])
            K.find_band[(1,), (1,)](w["rmin"], band)
        phi1 = n["phi"]
        K.phi_step[gn, b](d["phi"], phi1, band, k, c.kappa, c.chi * dt, w["EN"], w["V2D"], c.e_c, c.g_delta, ih2)
        K.phi_columns[gr, r](phi1, d["phi"], band, False, ml, mr)
        if k > 1:
            a, bb = w["a"], w["b"]
            K.band_load[gn, b](d["phi"], a, bb, band)
            for _ in range(k):
                K.phi_substep[gn, b](a, bb, band, c.kappa, c.chi * dt / k, w["EN"], w["V2D"], c.e_c, c.g_delta, ih2)
                K.phi_columns[gr, r](bb, a, band, True, ml, mr)
                a, bb = bb, a
            K.band_store[gn, b](a, phi1, band)
        # g, f_n of φ_{n+1}; the energy the φ update released
        K.degradation[gn, b](phi1, w["G1"])
        K.node_mass[gn, b](w["G1"], c.g_delta, w["F1"])
        K.booking[gr, r](d["phi"], phi1, d["vx"], d["vy"], w["G0"], w["G1"], w["F0"], w["F1"], w["EN"], c.e_c,
                         w["red"])
        K.book[(1,), (1,)](w["red"], h * h, 0.5 * c.kappa, w["total"])
        # modified Beeman: the first force and u_{n+1}, then P⁰(u_{n+1}), the second force, v_{n+1} and a_n
        K.first_force[gn, b](d["ux"], d["uy"], d["vx"], d["vy"], d["ax"], d["ay"], w["G1"], w["F0"], w["F1"], P, eta,
                             inv, ih2, dt, n["ux"], n["uy"], w["ANX"], w["ANY"])
        K.columns[gr, r](n["ux"], d["ux"], n["uy"], d["uy"], ml, mr)
        K.elements[gn, b](n["ux"], n["uy"], inv, c.j_min, False, w["E"], P)
        K.second_force[gn, b](d["vx"], d["vy"], d["ax"], d["ay"], w["G1"], w["F0"], w["F1"], P, eta, inv, ih2, dt,
                              w["ANX"], w["ANY"], n["vx"], n["vy"])
        K.columns[gr, r](n["vx"], d["vx"], n["vy"], d["vy"], ml, mr)
        K.columns[gr, r](d["ax"], d["ax"], d["ay"], d["ay"], ml, mr)
