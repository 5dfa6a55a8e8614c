"""CPU backend: the scheme of ``reference`` as fused, parallel Numba loops.

One step is two passes over the grid, each parallel over blocks of rows:

* pass 1 (``_pass_phi_force``): F and e of every element from u_n, the φ
  update (forward Euler + irreversibility), g(φ_{n+1}) averaged on elements,
  the first force ∇·P(u_n, φ_{n+1}), a_n, u_{n+1} and the velocity's partial
  Beeman sum; the block walks its rows keeping element and node rows in small
  ring buffers, so every element is evaluated once (plus a one-row halo);
* pass 2 (``_pass_second_force``): ∇·P(u_{n+1}, φ_{n+1}) and v_{n+1}.

φ, u and v are double-buffered (so blocks never race), a is updated in place.
The pointwise physics is passed in as compiled functions from
``dynfrac.model``; nothing here knows which energy or degradation it runs.
Peak memory: 12 fields per node (96 B in float64) plus a few rows per block.
"""
from __future__ import annotations

import os

import numba
import numpy as np
from numba import prange

from ..model import DEGRADATIONS, ENERGIES, KINETICS, ModelParameters
from .common import MIRROR, Boundaries, Grid, State, StepConstants

_OPTS = dict(cache=True, parallel=True, nogil=True, error_model="numpy")


@numba.njit(inline="always")
def _elem_F(ux, uy, j, i, inv):
    a, b, c, d = ux[j, i], ux[j, i + 1], ux[j + 1, i], ux[j + 1, i + 1]
    Fxx = 1.0 + ((b - a) + (d - c)) * inv
    Fxy = ((c - a) + (d - b)) * inv
    a, b, c, d = uy[j, i], uy[j, i + 1], uy[j + 1, i], uy[j + 1, i + 1]
    Fyx = ((b - a) + (d - c)) * inv
    Fyy = 1.0 + ((c - a) + (d - b)) * inv
    return Fxx, Fxy, Fyx, Fyy


@numba.njit(**_OPTS)
def _pass_phi_force(energy_fn, stress_fn, degr_fn, kin_fn,
                    phi0, ux0, uy0, vx0, vy0, ax, ay,
                    phi1, ux1, uy1, vx1, vy1,
                    eta, left, right, dt, h, kappa, chi, e_c, g_delta, j_min, nblocks, red):
    ny, nx = phi0.shape
    ne = nx - 1
    nint = ny - 2
    inv = 0.5 / h
    ih2 = 1.0 / (h * h)
    chidt = chi * dt
    for b in prange(nblocks):
        j0 = 1 + (b * nint) // nblocks
        j1 = 1 + ((b + 1) * nint) // nblocks
        red[b] = 0.0
        if j0 >= j1:
            continue
        Fr = np.empty((2, 4, ne))   # F of element rows r % 2
        Er = np.empty((2, ne))      # e of element rows
        Sr = np.empty((2, 4, ne))   # g_e ∂e/∂F of element rows
        G1 = np.empty((3, nx))      # g(φ_{n+1}) of node rows r % 3
        F1 = np.empty((3, nx))      # f(φ_{n+1})
        F0 = np.empty((3, nx))      # f(φ_n)
        Ph = np.empty(nx, phi1.dtype)  # φ_{n+1} of the current node row (stored precision)
        acc = 0.0
        if j0 - 1 >= 1:
            rr = j0 - 2
            s = rr % 2
            for i in range(ne):
                Fxx, Fxy, Fyx, Fyy = _elem_F(ux0, uy0, rr, i, inv)
                Fr[s, 0, i] = Fxx
                Fr[s, 1, i] = Fxy
                Fr[s, 2, i] = Fyx
                Fr[s, 3, i] = Fyy
                Er[s, i] = energy_fn(Fxx, Fxy, Fyx, Fyy, j_min)
        for r in range(j0 - 1, j1 + 1):
            # 1. element row r from u_n
            if r <= ny - 2:
                s = r % 2
                for i in range(ne):
                    Fxx, Fxy, Fyx, Fyy = _elem_F(ux0, uy0, r, i, inv)
                    Fr[s, 0, i] = Fxx
                    Fr[s, 1, i] = Fxy
                    Fr[s, 2, i] = Fyx
                    Fr[s, 3, i] = Fyy
                    Er[s, i] = energy_fn(Fxx, Fxy, Fyx, Fyy, j_min)
            # 2. φ_{n+1} on node row r
            q = r % 3
            if r >= 1 and r <= ny - 2:
                sl = (r - 1) % 2
                su = r % 2
                for i in range(1, nx - 1):
                    p = phi0[r, i]
                    g, dg, w, dw = degr_fn(p)
                    f, df = kin_fn(g, dg, g_delta)
                    F0[q, i] = f
                    e_node = 0.25 * (Er[sl, i - 1] + Er[sl, i] + Er[su, i - 1] + Er[su, i])
                    lap = (phi0[r, i + 1] + phi0[r, i - 1] + phi0[r + 1, i] + phi0[r - 1, i] - 4.0 * p) * ih2
                    v2 = vx0[r, i] * vx0[r, i] + vy0[r, i] * vy0[r, i]
                    G = kappa * lap - dg * e_node - dw * e_c + 0.5 * df * v2
                    pn = p + chidt * G
                    if pn > p:
                        pn = p
                    Ph[i] = pn
                Ph[0] = Ph[1] if left == MIRROR else phi0[r, 0]
                Ph[nx - 1] = Ph[nx - 2] if right == MIRROR else phi0[r, nx - 1]
                for i in (0, nx - 1):
                    g, dg, w, dw = degr_fn(phi0[r, i])
                    F0[q, i] = kin_fn(g, dg, g_delta)[0]
            else:
                for i in range(nx):
                    Ph[i] = phi0[r, i]
                    g, dg, w, dw = degr_fn(phi0[r, i])
                    F0[q, i] = kin_fn(g, dg, g_delta)[0]
            own = r >= j0 and r < j1
            for i in range(nx):
                pn = Ph[i]
                g, dg, w, dw = degr_fn(np.float64(pn))
                G1[q, i] = g
                F1[q, i] = kin_fn(g, dg, g_delta)[0]
                if own:
                    phi1[r, i] = pn
                    if i > 0 and i < nx - 1:
                        d = np.float64(pn) - phi0[r, i]
                        acc += d * d
            # 3. stressed element row r-1 with g(φ_{n+1})
            if r >= j0:
                rr = r - 1
                s = rr % 2
                qa = rr % 3
                for i in range(ne):
                    ge = 0.25 * (G1[qa, i] + G1[qa, i + 1] + G1[q, i] + G1[q, i + 1])
                    Pxx, Pxy, Pyx, Pyy = stress_fn(Fr[s, 0, i], Fr[s, 1, i], Fr[s, 2, i], Fr[s, 3, i], j_min)
                    Sr[s, 0, i] = ge * Pxx
                    Sr[s, 1, i] = ge * Pxy
                    Sr[s, 2, i] = ge * Pyx
                    Sr[s, 3, i] = ge * Pyy
            # 4. first force, a_n, u_{n+1}, partial v on node row r-1
            if r >= j0 + 1:
                jj = r - 1
                sl = (jj - 1) % 2
                su = jj % 2
                qj = jj % 3
                for i in range(1, nx - 1):
                    dxx = Sr[su, 0, i] - Sr[su, 0, i - 1] + Sr[sl, 0, i] - Sr[sl, 0, i - 1]
                    dxy = Sr[su, 1, i] - Sr[sl, 1, i] + Sr[su, 1, i - 1] - Sr[sl, 1, i - 1]
                    dyx = Sr[su, 2, i] - Sr[su, 2, i - 1] + Sr[sl, 2, i] - Sr[sl, 2, i - 1]
                    dyy = Sr[su, 3, i] - Sr[sl, 3, i] + Sr[su, 3, i - 1] - Sr[sl, 3, i - 1]
                    fx = (dxx + dxy) * inv
                    fy = (dyx + dyy) * inv
                    f1 = F1[qj, i]
                    rate = (f1 - F0[qj, i]) / dt
                    vx = np.float64(vx0[jj, i])
                    vy = np.float64(vy0[jj, i])
                    et = eta[i]
                    if et != 0.0:
                        dmx = et * ((vx0[jj, i + 1] + vx0[jj, i - 1] + vx0[jj + 1, i] + vx0[jj - 1, i] - 4.0 * vx) * ih2)
                        dmy = et * ((vy0[jj, i + 1] + vy0[jj, i - 1] + vy0[jj + 1, i] + vy0[jj - 1, i] - 4.0 * vy) * ih2)
                    else:
                        dmx = 0.0
                        dmy = 0.0
                    anx = (fx - rate * vx) / f1 + dmx
                    any_ = (fy - rate * vy) / f1 + dmy
                    apx = np.float64(ax[jj, i])
                    apy = np.float64(ay[jj, i])
                    ux1[jj, i] = ux0[jj, i] + vx * dt + (4.0 * anx - apx) * dt * dt / 6.0
                    uy1[jj, i] = uy0[jj, i] + vy * dt + (4.0 * any_ - apy) * dt * dt / 6.0
                    # v_{n+1} = v_n + (5 ã + 8 a_n − a_{n−1}) Δt/12, with ã = ∇·P_{n+1}/f1 + (a_n − ∇·P_n/f1)
                    vx1[jj, i] = vx + (5.0 * (anx - fx / f1) + 8.0 * anx - apx) * dt / 12.0
                    vy1[jj, i] = vy + (5.0 * (any_ - fy / f1) + 8.0 * any_ - apy) * dt / 12.0
                    ax[jj, i] = anx
                    ay[jj, i] = any_
                if left == MIRROR:
                    ux1[jj, 0] = ux1[jj, 1]
                    uy1[jj, 0] = uy1[jj, 1]
                    vx1[jj, 0] = vx1[jj, 1]
                    vy1[jj, 0] = vy1[jj, 1]
                    ax[jj, 0] = ax[jj, 1]
                    ay[jj, 0] = ay[jj, 1]
                else:
                    ux1[jj, 0] = ux0[jj, 0]
                    uy1[jj, 0] = uy0[jj, 0]
                    vx1[jj, 0] = vx0[jj, 0]
                    vy1[jj, 0] = vy0[jj, 0]
                k = nx - 1
                if right == MIRROR:
                    ux1[jj, k] = ux1[jj, k - 1]
                    uy1[jj, k] = uy1[jj, k - 1]
                    vx1[jj, k] = vx1[jj, k - 1]
                    vy1[jj, k] = vy1[jj, k - 1]
                    ax[jj, k] = ax[jj, k - 1]
                    ay[jj, k] = ay[jj, k - 1]
                else:
                    ux1[jj, k] = ux0[jj, k]
                    uy1[jj, k] = uy0[jj, k]
                    vx1[jj, k] = vx0[jj, k]
                    vy1[jj, k] = vy0[jj, k]
        red[b] = acc


@numba.njit(**_OPTS)
def _pass_second_force(stress_fn, degr_fn, kin_fn, phi1, ux1, uy1, vx1, vy1,
                       left, right, dt, h, g_delta, j_min, nblocks):
    ny, nx = phi1.shape
    ne = nx - 1
    nint = ny - 2
    inv = 0.5 / h
    c5 = 5.0 * dt / 12.0
    for b in prange(nblocks):
        j0 = 1 + (b * nint) // nblocks
        j1 = 1 + ((b + 1) * nint) // nblocks
        if j0 >= j1:
            continue
        Sr = np.empty((2, 4, ne))
        G1 = np.empty((2, nx))
        F1 = np.empty((2, nx))
        for r in range(j0 - 1, j1 + 1):
            q = r % 2
            for i in range(nx):
                g, dg, w, dw = degr_fn(np.float64(phi1[r, i]))
                G1[q, i] = g
                F1[q, i] = kin_fn(g, dg, g_delta)[0]
            if r >= j0:
                rr = r - 1
                s = rr % 2
                qa = rr % 2
                for i in range(ne):
                    ge = 0.25 * (G1[qa, i] + G1[qa, i + 1] + G1[q, i] + G1[q, i + 1])
                    Fxx, Fxy, Fyx, Fyy = _elem_F(ux1, uy1, rr, i, inv)
                    Pxx, Pxy, Pyx, Pyy = stress_fn(Fxx, Fxy, Fyx, Fyy, j_min)
                    Sr[s, 0, i] = ge * Pxx
                    Sr[s, 1, i] = ge * Pxy
                    Sr[s, 2, i] = ge * Pyx
                    Sr[s, 3, i] = ge * Pyy
            if r >= j0 + 1:
                jj = r - 1
                sl = (jj - 1) % 2
                su = jj % 2
                qj = jj % 2
                for i in range(1, nx - 1):
                    dxx = Sr[su, 0, i] - Sr[su, 0, i - 1] + Sr[sl, 0, i] - Sr[sl, 0, i - 1]
                    dxy = Sr[su, 1, i] - Sr[sl, 1, i] + Sr[su, 1, i - 1] - Sr[sl, 1, i - 1]
                    dyx = Sr[su, 2, i] - Sr[su, 2, i - 1] + Sr[sl, 2, i] - Sr[sl, 2, i - 1]
                    dyy = Sr[su, 3, i] - Sr[sl, 3, i] + Sr[su, 3, i - 1] - Sr[sl, 3, i - 1]
                    f1 = F1[qj, i]
                    vx1[jj, i] = vx1[jj, i] + c5 * ((dxx + dxy) * inv / f1)
                    vy1[jj, i] = vy1[jj, i] + c5 * ((dyx + dyy) * inv / f1)
                if left == MIRROR:
                    vx1[jj, 0] = vx1[jj, 1]
                    vy1[jj, 0] = vy1[jj, 1]
                if right == MIRROR:
                    vx1[jj, nx - 1] = vx1[jj, nx - 2]
                    vy1[jj, nx - 1] = vy1[jj, nx - 2]


def default_blocks(ny: int) -> int:
    """Row blocks per pass: a few per thread, each at least 8 rows."""
    t = numba.get_num_threads()
    return max(1, min(4 * t, (ny - 2) // 8))


class CpuStepper:
    """Advance a ``State`` with the fused Numba kernels (same arguments as ReferenceStepper)."""

    name = "cpu"

    def __init__(self, params: ModelParameters, grid: Grid, dt: float, boundaries: Boundaries | None = None,
                 damping: np.ndarray | None = None, check_stability: bool = True, nblocks: int | None = None):
        if check_stability:
            params.check_time_step(dt, grid.spacing)
        self.params, self.grid, self.dt = params, grid, float(dt)
        self.boundaries = boundaries or Boundaries()
        self.const = StepConstants.from_params(params, grid.spacing, dt)
        self.fns = (ENERGIES[params.energy].energy, ENERGIES[params.energy].stress,
                    DEGRADATIONS[params.degradation].fn, KINETICS[params.kinetic].fn)
        self.damping = np.zeros(grid.nx) if damping is None else np.ascontiguousarray(damping, dtype=np.float64)
        self.nblocks = nblocks or default_blocks(grid.ny)
        self._spare: dict | None = None

    def _buffers(self, s: State):
        if self._spare is None or self._spare["phi"].dtype != s.dtype or self._spare["phi"].shape != s.phi.shape:
            self._spare = {k: np.empty_like(s.phi) for k in ("phi", "ux", "uy", "vx", "vy")}
        return self._spare

    def step(self, s: State, nsteps: int = 1) -> State:
        c = self.const
        left, right = self.boundaries.codes
        en, st, dg, kn = self.fns
        red = np.zeros(self.nblocks)
        for _ in range(nsteps):
            sp = self._buffers(s)
            p1, ux1, uy1, vx1, vy1 = sp["phi"], sp["ux"], sp["uy"], sp["vx"], sp["vy"]
            _pass_phi_force(en, st, dg, kn, s.phi, s.ux, s.uy, s.vx, s.vy, s.ax, s.ay,
                            p1, ux1, uy1, vx1, vy1, self.damping, left, right,
                            c.dt, c.spacing, c.kappa, c.chi, c.e_c, c.g_delta, c.j_min, self.nblocks, red)
            for new, old in ((p1, s.phi), (ux1, s.ux), (uy1, s.uy), (vx1, s.vx), (vy1, s.vy)):
                new[0] = old[0]
                new[-1] = old[-1]
            _pass_second_force(st, dg, kn, p1, ux1, uy1, vx1, vy1, left, right,
                               c.dt, c.spacing, c.g_delta, c.j_min, self.nblocks)
            s.dissipated += float(red.sum()) * c.spacing * c.spacing / (c.chi * c.dt)
            self._spare = {"phi": s.phi, "ux": s.ux, "uy": s.uy, "vx": s.vx, "vy": s.vy}
            s.phi, s.ux, s.uy, s.vx, s.vy = p1, ux1, uy1, vx1, vy1
            s.step += 1
        return s
