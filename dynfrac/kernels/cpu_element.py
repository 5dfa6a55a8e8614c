"""CPU backend with the element-consistent mass (``model.mass = "element"``): the reference scheme with
f_n = f(ḡ_n), ḡ_n the mean g_e of the node's four elements, as parallel Numba passes.

Why not in the fused sweep of ``dynfrac.kernels.cpu``: there a node's f comes from its own φ, evaluated
in the same row pass that updates φ; the element mass needs φ_{n+1} of the rows above and below first (and
the φ drive needs |v|² of the 3 × 3 nodes), i.e. another row of lag in every ring of that sweep. Here each
stage of ``ReferenceStepper._one`` is one ``prange`` pass over the grid (``cpu_element_kernels``): F, e, P⁰
at the elements; g, f_n; e at the nodes and the drive's |v|²; the φ step (and its sub-steps on the damaged
band, ``reference.phi_band``); the booking; the first force and u_{n+1}; P⁰(u_{n+1}); the second force,
v_{n+1} and a_n. ≈ 2–3× the memory traffic of the fused sweep, parallel and compiled; every result agrees
with the reference (``ReferenceStepper`` with the same parameters) to round-off, and is bitwise independent
of the thread count (each node is computed by one thread; the booking is summed per row, rows in order).

Memory: the state's 7 fields, 5 spare buffers in its precision, 2 more for the φ sub-steps, and 15 float64
work arrays (≈ 190 B/node in float64 in all).
"""
from __future__ import annotations

import numpy as np

from ..model import ModelParameters
from .cache import kernel_module
from .common import MIRROR, Boundaries, Grid, State, StepperBase
from .reference import phi_band


class CpuElementStepper(StepperBase):
    """Advance a ``State`` with the element mass (same arguments as ReferenceStepper; ``params.mass`` must be
    'element')."""

    name = "cpu"

    def __init__(self, params: ModelParameters, grid: Grid, dt: float, boundaries: Boundaries | None = None,
                 damping: np.ndarray | None = None, check_stability: bool = True, phi_substeps: int = 1,
                 nblocks: int | None = None):
        if params.mass != "element":
            raise ValueError(f"CpuElementStepper: model.mass must be 'element', got {params.mass!r}")
        self._init_common(params, grid, dt, boundaries, check_stability, phi_substeps)
        self.kernels = kernel_module("cpu_element_kernels", energy=params.energy, degradation=params.degradation,
                                     kinetic=params.kinetic)
        self.damping = np.zeros(grid.nx) if damping is None else damping
        self._work: dict | None = None

    @property
    def damping(self) -> np.ndarray:
        return self._damping

    @damping.setter
    def damping(self, damping) -> None:
        """η per column, shape (nx,) (moved by the run loop every tick; read on every step)."""
        self._damping = np.ascontiguousarray(damping, dtype=np.float64)

    def _buffers(self, s: State) -> dict:
        ny, nx = s.phi.shape
        w = self._work
        if w is None or w["phi"].dtype != s.dtype or w["phi"].shape != s.phi.shape:
            node = lambda: np.zeros((ny, nx))  # noqa: E731
            elem = lambda: np.zeros((ny - 1, nx - 1))  # noqa: E731
            w = {k: np.empty_like(s.phi) for k in ("phi", "ux", "uy", "vx", "vy", "sub_a", "sub_b")}
            w.update({k: node() for k in ("G0", "G1", "F0", "F1", "EN", "V2D", "ANX", "ANY")})
            w.update({k: elem() for k in ("E", "Pxx", "Pxy", "Pyx", "Pyy")})
            w["red"] = np.zeros((ny, 2))
            w["kap"] = np.zeros(ny)
            self._work = w
        return w

    def allocated_bytes(self) -> int:
        """Bytes held by the stepper itself (spare buffers and work arrays), excluding the state."""
        return (sum(a.nbytes for a in self._work.values()) if self._work else 0) + self._damping.nbytes

    def step(self, s: State, nsteps: int = 1) -> State:
        """Advance ``s`` by ``nsteps`` steps in place (its φ, u, v arrays are swapped with the stepper's spare
        buffers; a is updated in place); returns ``s``."""
        if nsteps <= 0:
            return s
        if s.phi.shape != (self.grid.ny, self.grid.nx):
            raise ValueError(f"state shape {s.phi.shape} does not match the grid {self.grid.shape}")
        for _ in range(nsteps):
            self._one(s, self._buffers(s))
        return s

    def _one(self, s: State, w: dict) -> None:
        k_, c, h, dt = self.kernels, self.const, self.grid.spacing, self.dt
        ny = s.phi.shape[0]
        inv, ih2 = 0.5 / h, 1.0 / (h * h)
        ml, mr = (code == MIRROR for code in self.boundaries.codes)
        P = (w["Pxx"], w["Pxy"], w["Pyx"], w["Pyy"])
        eta = self._damping
        # F, e, P⁰ of u_n; g and f_n of φ_n; e at the nodes and the φ drive's |v|²
        k_.elements(s.ux, s.uy, inv, c.j_min, True, w["E"], *P)
        k_.degradation(s.phi, w["G0"])
        k_.node_mass(w["G0"], c.g_delta, w["F0"])
        k_.drive(s.vx, s.vy, w["E"], w["EN"], w["V2D"])
        # φ_{n+1}: one step (without κ∇²φ off the damaged band when sub-stepping), then the band's sub-steps
        kap, k = w["kap"], self.phi_substeps
        band = phi_band(s.phi) if k > 1 else None
        kap[:] = c.kappa if k == 1 else 0.0
        if band is not None:
            kap[band[0]:band[1]] = c.kappa
        phi1 = w["phi"]
        phi1[0], phi1[-1] = s.phi[0], s.phi[-1]
        k_.phi_euler_rows(s.phi, phi1, 1, ny - 1, kap, c.chi * dt, w["EN"], w["V2D"], c.e_c, c.g_delta, ih2, ml, mr)
        if band is not None:
            ja, jb = band
            a, b = w["sub_a"], w["sub_b"]
            k_.copy_rows(s.phi, a, ja - 1, jb + 1)
            b[ja - 1], b[jb] = s.phi[ja - 1], s.phi[jb]  # held at φ_n through the sub-steps
            kap[:] = c.kappa
            for _ in range(k):
                k_.phi_euler_rows(a, b, ja, jb, kap, c.chi * dt / k, w["EN"], w["V2D"], c.e_c, c.g_delta, ih2, ml, mr)
                a, b = b, a
            k_.copy_rows(a, phi1, ja, jb)
        # g, f_n of φ_{n+1}; the energy the φ update released
        k_.degradation(phi1, w["G1"])
        k_.node_mass(w["G1"], c.g_delta, w["F1"])
        red = w["red"]
        k_.booking(s.phi, phi1, s.vx, s.vy, w["G0"], w["G1"], w["F0"], w["F1"], w["EN"], c.e_c, red)
        s.dissipated += float(np.sum(red[:, 0])) * h * h - 0.5 * c.kappa * float(np.sum(red[:, 1]))
        # modified Beeman: the first force and u_{n+1}, then P⁰(u_{n+1}), the second force, v_{n+1} and a_n
        k_.first_force(s.ux, s.uy, s.vx, s.vy, s.ax, s.ay, w["G1"], w["F0"], w["F1"], *P, eta, inv, ih2, dt, ml, mr,
                       w["ux"], w["uy"], w["ANX"], w["ANY"])
        k_.elements(w["ux"], w["uy"], inv, c.j_min, False, w["E"], *P)
        k_.second_force(s.vx, s.vy, s.ax, s.ay, w["G1"], w["F0"], w["F1"], *P, eta, inv, ih2, dt, ml, mr,
                        w["ANX"], w["ANY"], w["vx"], w["vy"])
        for name in ("phi", "ux", "uy", "vx", "vy"):
            new = w[name]
            w[name] = getattr(s, name)
            setattr(s, name, new)
        s.step += 1
