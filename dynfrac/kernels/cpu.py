"""CPU backend: the scheme of ``reference`` as fused, parallel Numba loops.

The work of a step is one sweep over the grid, parallel over blocks of rows.
The sweep that starts step n+1 also finishes step n: both force evaluations
it needs, ∇·(g_e(φ_{n+1}) P⁰(u_{n+1})) (step n's second force) and
∇·(g_e(φ_{n+2}) P⁰(u_{n+1})) (step n+1's first force), use the same
undegraded stress P⁰ = ∂e/∂F(u_{n+1}), so F, e and P⁰ of every element are
evaluated once per step. Walking its rows upwards, a block

1. evaluates g, f, 1/f (and g', w', f') of φ_{n+1} on node row k+1, and F,
   e and P⁰ of element row k from u_{n+1};
2. completes v_{n+1} on node row k: the partial Beeman sum left by the
   previous sweep plus 5Δt/12 · ∇·(g_e(φ_{n+1}) P⁰)/f(φ_{n+1});
3. updates φ on node row k (forward Euler + irreversibility) and evaluates
   g, f, 1/f of φ_{n+2} there;
4. degrades the stress of element row k−1 with g_e(φ_{n+2});
5. on node row k−1: the first force, a_{n+1} (with the Kelvin damping term
   η∇²v_{n+1}), u_{n+2} and the partial Beeman sum of v_{n+2}.

Row quantities live in small per-block ring buffers of whole rows, so each
element and node is evaluated once plus a halo of one to two rows at each
block edge (recomputed identically by both neighbours, hence results are
bitwise independent of the number of blocks). ``step(state, nsteps)`` runs
nsteps + 1 sweeps: the first has no second force to finish (v_n is already
complete) and a final, lighter sweep (``_finish``) completes v in place.

φ, u and v are double-buffered (so blocks never race), a is updated in
place; the state's fields are swapped with the spare buffers every sweep.
All arithmetic is float64 whatever the storage precision; fields are rounded
to it exactly where the reference rounds them (φ_{n+1}, u_{n+1}, v_{n+1}).
The dissipation is summed per row and the rows summed in a fixed order.

The pointwise physics is passed in as compiled functions from
``dynfrac.model``; nothing here knows which energy or degradation it runs.
They are recompiled here from their Python source with NumPy's error model
(no ZeroDivisionError checks), which lets LLVM vectorise the loops that call
them; the arithmetic, and so every result, is unchanged.

Peak memory: 12 fields per node (96 B in float64) plus ~60 rows per block.
"""
from __future__ import annotations

from functools import lru_cache

import numba
import numpy as np
from numba import prange

from ..model import DEGRADATIONS, ENERGIES, KINETICS, ModelParameters
from .common import MIRROR, Boundaries, Grid, State, StepConstants

_OPTS = dict(parallel=True, nogil=True, error_model="numpy")
_HELP = dict(nogil=True, error_model="numpy")

# --- per-block scratch layout: float64 rows ----------------------------------
# node rows of φ_c (ring of 2): g, 1/f
_G1, _IF1 = 0, 2
# element rows: e (ring of 2), P⁰ (4 components, ring of 3), g_e(φ_c), g_e(φ_{c+1}) (rings of 2)
_E, _P, _GE1, _GE2 = 4, 6, 18, 20
# node rows of φ_{c+1} (ring of 2): g, 1/f, (f(φ_{c+1}) − f(φ_c))/(Δt f(φ_{c+1}))
_G2, _IF2, _RF = 22, 24, 26
_NR64 = 28
# --- per-block scratch rows in the state's precision ---------------------------
# φ_{c+1} of a halo row; complete v_c (rings of 3)
_PH, _VX, _VY = 0, 1, 4
_NRS = 7


@lru_cache(maxsize=None)
def _numpy_error_model(fn):
    """``fn`` (a model function) compiled from its own source with NumPy's error model."""
    return numba.njit(inline="always", error_model="numpy", nogil=True)(fn.py_func)


# --- row stages ---------------------------------------------------------------
# Each is one loop over a row, written so that LLVM vectorises it: no branches
# but selects, and few enough distinct rows (pointers) that the overlap checks
# LLVM must emit stay under its limit.

@numba.njit(**_HELP)
def _g_row(degr_fn, kin_fn, phi, r, g_delta, out, sg, sif):
    """g and 1/f of φ = phi[r] into out[sg], out[sif]."""
    for i in range(phi.shape[1]):
        g, dg, w, dw = degr_fn(np.float64(phi[r, i]))
        f, df = kin_fn(g, dg, g_delta)
        out[sg, i] = g
        out[sif, i] = 1.0 / f


@numba.njit(**_HELP)
def _elem_row(energy_fn, stress_fn, ux, uy, m, inv, j_min, out, se, sp, sga, sgb, sge, energy, degr):
    """Element row m (nodes m, m+1) of u: P⁰ → out[sp:sp+4]; if ``energy``, e → out[se]; if
    ``degr``, g_e → out[sge], the corner mean of g on node rows out[sga], out[sgb]."""
    ne = ux.shape[1] - 1
    for i in range(ne):
        a, b, c, d = np.float64(ux[m, i]), np.float64(ux[m, i + 1]), np.float64(ux[m + 1, i]), np.float64(ux[m + 1, i + 1])
        Fxx = 1.0 + ((b - a) + (d - c)) * inv
        Fxy = ((c - a) + (d - b)) * inv
        a, b, c, d = np.float64(uy[m, i]), np.float64(uy[m, i + 1]), np.float64(uy[m + 1, i]), np.float64(uy[m + 1, i + 1])
        Fyx = ((b - a) + (d - c)) * inv
        Fyy = 1.0 + ((c - a) + (d - b)) * inv
        if energy:
            out[se, i] = energy_fn(Fxx, Fxy, Fyx, Fyy, j_min)
        Pxx, Pxy, Pyx, Pyy = stress_fn(Fxx, Fxy, Fyx, Fyy, j_min)
        out[sp, i] = Pxx
        out[sp + 1, i] = Pxy
        out[sp + 2, i] = Pyx
        out[sp + 3, i] = Pyy
        if degr:
            out[sge, i] = 0.25 * (out[sga, i] + out[sga, i + 1] + out[sgb, i] + out[sgb, i + 1])


@numba.njit(**_HELP)
def _ge_row(out, sga, sgb, sge):
    """out[sge] = corner mean of g on node rows out[sga], out[sgb] (one element row)."""
    for i in range(out.shape[1] - 1):
        out[sge, i] = 0.25 * (out[sga, i] + out[sga, i + 1] + out[sgb, i] + out[sgb, i + 1])


@numba.njit(inline="always")
def _div(s, pl, pu, gl, gu, i):
    """One component of ∇·(g_e P⁰)/(2/Δ... ) at node i between element rows l (below) and u (above):
    pl, pu are the rows of the component's ∂x part (pl+1, pu+1 its ∂y part), gl, gu the g_e rows."""
    ur, ul, lr, ll = s[gu, i], s[gu, i - 1], s[gl, i], s[gl, i - 1]
    dx = ur * s[pu, i] - ul * s[pu, i - 1] + lr * s[pl, i] - ll * s[pl, i - 1]
    dy = ur * s[pu + 1, i] - lr * s[pl + 1, i] + ul * s[pu + 1, i - 1] - ll * s[pl + 1, i - 1]
    return dx + dy


@numba.njit(**_HELP)
def _complete_v(vpx, vpy, r, s, pl, pu, gl, gu, sif, inv, c5, wx, rw, wy, rwy, left, right):
    """v = vp[r] + c5 ∇·(g_e P⁰)/f on node row r → wx[rw], wy[rwy] (stored precision)."""
    nx = vpx.shape[1]
    for i in range(1, nx - 1):
        fi = s[sif, i]
        wx[rw, i] = vpx[r, i] + c5 * (_div(s, pl, pu, gl, gu, i) * inv * fi)
        wy[rwy, i] = vpy[r, i] + c5 * (_div(s, pl + 2, pu + 2, gl, gu, i) * inv * fi)
    if left == MIRROR:
        wx[rw, 0] = wx[rw, 1]
        wy[rwy, 0] = wy[rwy, 1]
    else:
        wx[rw, 0] = vpx[r, 0]
        wy[rwy, 0] = vpy[r, 0]
    k = nx - 1
    if right == MIRROR:
        wx[rw, k] = wx[rw, k - 1]
        wy[rwy, k] = wy[rwy, k - 1]
    else:
        wx[rw, k] = vpx[r, k]
        wy[rwy, k] = vpy[r, k]


@numba.njit(**_HELP)
def _phi_row(degr_fn, kin_fn, phi0, r, sc, el, eu, vs, rv, dst, rd, sg2, sif2, srf, left, right,
             kappa, chidt, e_c, g_delta, ih2, idt):
    """φ_{c+1} on node row r → dst[rd] (stored precision), and g, 1/f, rate/f of it → sc rows."""
    nx = phi0.shape[1]
    for i in range(1, nx - 1):
        p = np.float64(phi0[r, i])
        g0, dg0, w0, dw0 = degr_fn(p)
        f0, df0 = kin_fn(g0, dg0, g_delta)
        e_node = 0.25 * (sc[el, i - 1] + sc[el, i] + sc[eu, i - 1] + sc[eu, i])
        lap = (np.float64(phi0[r, i + 1]) + np.float64(phi0[r, i - 1]) + np.float64(phi0[r + 1, i])
               + np.float64(phi0[r - 1, i]) - 4.0 * p) * ih2
        vx = np.float64(vs[_VX + rv, i])
        vy = np.float64(vs[_VY + rv, i])
        G = kappa * lap - dg0 * e_node - dw0 * e_c + 0.5 * df0 * (vx * vx + vy * vy)
        pn = p + chidt * G
        dst[rd, i] = p if pn > p else pn
        g, dg, w, dw = degr_fn(np.float64(dst[rd, i]))
        f, df = kin_fn(g, dg, g_delta)
        fi = 1.0 / f
        sc[sg2, i] = g
        sc[sif2, i] = fi
        sc[srf, i] = (f - f0) * idt * fi
    dst[rd, 0] = dst[rd, 1] if left == MIRROR else phi0[r, 0]
    dst[rd, nx - 1] = dst[rd, nx - 2] if right == MIRROR else phi0[r, nx - 1]
    for i in (0, nx - 1):
        g, dg, w, dw = degr_fn(np.float64(dst[rd, i]))
        sc[sg2, i] = g


@numba.njit(**_HELP)
def _dissipation(phi1, phi0, r):
    """Σ_interior (phi1[r] − phi0[r])², summed in a fixed order."""
    nx = phi0.shape[1]
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    nq = (nx - 2) // 4
    for q in range(nq):
        i = 1 + 4 * q
        d0 = np.float64(phi1[r, i]) - np.float64(phi0[r, i])
        d1 = np.float64(phi1[r, i + 1]) - np.float64(phi0[r, i + 1])
        d2 = np.float64(phi1[r, i + 2]) - np.float64(phi0[r, i + 2])
        d3 = np.float64(phi1[r, i + 3]) - np.float64(phi0[r, i + 3])
        a0 += d0 * d0
        a1 += d1 * d1
        a2 += d2 * d2
        a3 += d3 * d3
    for i in range(1 + 4 * nq, nx - 1):
        d0 = np.float64(phi1[r, i]) - np.float64(phi0[r, i])
        a0 += d0 * d0
    return (a0 + a1) + (a2 + a3)


@numba.njit(**_HELP)
def _first_force_1(sc, pl, pu, gl, gu, sif2, srf, vs, rl, rc, ru, eta, u0, a, u1, v1, j, left, right,
                   inv, ih2, dt, dt6, dt12):
    """One component of the first force on node row j: a_c → a, u_{c+1} → u1, partial v_{c+1} → v1."""
    nx = u0.shape[1]
    for i in range(1, nx - 1):
        fx = _div(sc, pl, pu, gl, gu, i) * inv
        fi = sc[sif2, i]
        vx = np.float64(vs[rc, i])
        lx = (np.float64(vs[rc, i + 1]) + np.float64(vs[rc, i - 1]) + np.float64(vs[ru, i])
              + np.float64(vs[rl, i]) - 4.0 * vx) * ih2
        # ã − ∇·(g_e P⁰(u_{c+1}))/f: the part of step c's second acceleration known now
        tx = eta[i] * lx - sc[srf, i] * vx
        anx = fx * fi + tx
        apx = np.float64(a[j, i])
        u1[j, i] = np.float64(u0[j, i]) + vx * dt + (4.0 * anx - apx) * dt6
        v1[j, i] = vx + (5.0 * tx + 8.0 * anx - apx) * dt12
        a[j, i] = anx
    k = nx - 1
    if left == MIRROR:
        u1[j, 0] = u1[j, 1]
        v1[j, 0] = v1[j, 1]
        a[j, 0] = a[j, 1]
    else:
        u1[j, 0] = u0[j, 0]
        v1[j, 0] = vs[rc, 0]
    if right == MIRROR:
        u1[j, k] = u1[j, k - 1]
        v1[j, k] = v1[j, k - 1]
        a[j, k] = a[j, k - 1]
    else:
        u1[j, k] = u0[j, k]
        v1[j, k] = vs[rc, k]


@numba.njit(**_HELP)
def _copy_row(src, r, dst, rd):
    for i in range(src.shape[1]):
        dst[rd, i] = src[r, i]


# --- sweeps -------------------------------------------------------------------

@numba.njit(**_OPTS)
def _sweep(energy_fn, stress_fn, degr_fn, kin_fn,
           phi0, ux0, uy0, vx0, vy0, ax, ay,
           phi1, ux1, uy1, vx1, vy1,
           eta, left, right, dt, h, kappa, chi, e_c, g_delta, j_min,
           second, nblocks, scratch, scratch_s, red):
    """One sweep: (φ_c, u_c, v_c partial if ``second`` else complete, a_{c−1})
    → (φ_{c+1}, u_{c+1}, v_{c+1} partial, a_c in place); red[r] = Σ_row (Δφ)²."""
    ny, nx = phi0.shape
    nint = ny - 2
    inv = 0.5 / h
    ih2 = 1.0 / (h * h)
    chidt = chi * dt
    idt = 1.0 / dt
    dt6 = dt * dt / 6.0
    dt12 = dt / 12.0
    c5 = 5.0 * dt / 12.0
    for b in prange(nblocks):
        if b == 0:
            for src, dst in ((phi0, phi1), (ux0, ux1), (uy0, uy1), (vx0, vx1), (vy0, vy1)):
                _copy_row(src, 0, dst, 0)
                _copy_row(src, ny - 1, dst, ny - 1)
            red[0] = 0.0
            red[ny - 1] = 0.0
        j0 = 1 + (b * nint) // nblocks
        j1 = 1 + ((b + 1) * nint) // nblocks
        if j0 >= j1:
            continue
        sc = scratch[b]
        ss = scratch_s[b]
        # prologue: g(φ_c) on node row j0−1 (and j0−2), element row j0−2
        if second:
            for r in range(max(j0 - 2, 0), j0):
                _g_row(degr_fn, kin_fn, phi0, r, g_delta, sc, _G1 + r % 2, _IF1 + r % 2)
        if j0 - 2 >= 0:
            m = j0 - 2
            if second:
                _elem_row(energy_fn, stress_fn, ux0, uy0, m, inv, j_min, sc, _E + m % 2, _P + 4 * (m % 3),
                          _G1 + m % 2, _G1 + (m + 1) % 2, _GE1 + m % 2, True, True)
            else:
                _elem_row(energy_fn, stress_fn, ux0, uy0, m, inv, j_min, sc, _E + m % 2, _P + 4 * (m % 3),
                          0, 0, 0, True, False)
        for k in range(j0 - 1, j1 + 1):
            # 1. g(φ_c) on node row k+1; e, P⁰ (and g_e(φ_c)) of element row k
            if second and k + 1 <= ny - 1:
                r = k + 1
                _g_row(degr_fn, kin_fn, phi0, r, g_delta, sc, _G1 + r % 2, _IF1 + r % 2)
            if k <= ny - 2:
                if second:
                    _elem_row(energy_fn, stress_fn, ux0, uy0, k, inv, j_min, sc, _E + k % 2, _P + 4 * (k % 3),
                              _G1 + k % 2, _G1 + (k + 1) % 2, _GE1 + k % 2, True, True)
                else:
                    _elem_row(energy_fn, stress_fn, ux0, uy0, k, inv, j_min, sc, _E + k % 2, _P + 4 * (k % 3),
                              0, 0, 0, True, False)
            # 2. complete v_c on node row k
            rv = k % 3
            if second and k >= 1 and k <= ny - 2:
                _complete_v(vx0, vy0, k, sc, _P + 4 * ((k - 1) % 3), _P + 4 * (k % 3), _GE1 + (k - 1) % 2,
                            _GE1 + k % 2, _IF1 + k % 2, inv, c5, ss, _VX + rv, ss, _VY + rv, left, right)
            else:
                _copy_row(vx0, k, ss, _VX + rv)
                _copy_row(vy0, k, ss, _VY + rv)
            # 3. φ_{c+1} on node row k, with g, 1/f and rate/f of it
            q = k % 2
            if k >= 1 and k <= ny - 2:
                own = k >= j0 and k < j1
                dst, rd = (phi1, k) if own else (ss, _PH)
                _phi_row(degr_fn, kin_fn, phi0, k, sc, _E + (k - 1) % 2, _E + q, ss, rv, dst, rd,
                         _G2 + q, _IF2 + q, _RF + q, left, right, kappa, chidt, e_c, g_delta, ih2, idt)
                if own:
                    red[k] = _dissipation(phi1, phi0, k)
            else:
                _g_row(degr_fn, kin_fn, phi0, k, g_delta, sc, _G2 + q, _IF2 + q)
            # 4. g_e(φ_{c+1}) of element row k−1
            if k >= j0:
                _ge_row(sc, _G2 + (k - 1) % 2, _G2 + q, _GE2 + (k - 1) % 2)
            # 5. node row k−1: first force, a_c, u_{c+1}, partial v_{c+1}
            if k >= j0 + 1:
                j = k - 1
                pl = _P + 4 * ((j - 1) % 3)
                pu = _P + 4 * (j % 3)
                gl = _GE2 + (j - 1) % 2
                gu = _GE2 + j % 2
                rl, rc, ru = (j - 1) % 3, j % 3, (j + 1) % 3
                _first_force_1(sc, pl, pu, gl, gu, _IF2 + j % 2, _RF + j % 2, ss, _VX + rl, _VX + rc, _VX + ru,
                               eta, ux0, ax, ux1, vx1, j, left, right, inv, ih2, dt, dt6, dt12)
                _first_force_1(sc, pl + 2, pu + 2, gl, gu, _IF2 + j % 2, _RF + j % 2, ss, _VY + rl, _VY + rc,
                               _VY + ru, eta, uy0, ay, uy1, vy1, j, left, right, inv, ih2, dt, dt6, dt12)


@numba.njit(**_OPTS)
def _finish(energy_fn, stress_fn, degr_fn, kin_fn, phi, ux, uy, vx, vy, left, right, dt, h, g_delta, j_min,
            nblocks, scratch):
    """Complete the partial v in place: v += 5Δt/12 ∇·(g_e(φ) P⁰(u))/f(φ) (as step 2 of ``_sweep``)."""
    ny, nx = phi.shape
    nint = ny - 2
    inv = 0.5 / h
    c5 = 5.0 * dt / 12.0
    for b in prange(nblocks):
        j0 = 1 + (b * nint) // nblocks
        j1 = 1 + ((b + 1) * nint) // nblocks
        if j0 >= j1:
            continue
        sc = scratch[b]
        r = j0 - 1
        _g_row(degr_fn, kin_fn, phi, r, g_delta, sc, _G1 + r % 2, _IF1 + r % 2)
        for r in range(j0, j1 + 1):
            _g_row(degr_fn, kin_fn, phi, r, g_delta, sc, _G1 + r % 2, _IF1 + r % 2)
            m = r - 1
            _elem_row(energy_fn, stress_fn, ux, uy, m, inv, j_min, sc, 0, _P + 4 * (m % 3),
                      _G1 + m % 2, _G1 + r % 2, _GE1 + m % 2, False, True)
            if r >= j0 + 1:
                j = r - 1
                _complete_v(vx, vy, j, sc, _P + 4 * ((j - 1) % 3), _P + 4 * (j % 3), _GE1 + (j - 1) % 2,
                            _GE1 + j % 2, _IF1 + j % 2, inv, c5, vx, j, vy, j, left, right)


def default_blocks(ny: int) -> int:
    """Row blocks per sweep: a few per thread, each at least 16 rows."""
    t = numba.get_num_threads()
    return max(1, min(2 * t, (ny - 2) // 16))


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
        self.fns = tuple(_numpy_error_model(f) for f in (
            ENERGIES[params.energy].energy, ENERGIES[params.energy].stress,
            DEGRADATIONS[params.degradation].fn, KINETICS[params.kinetic].fn))
        self.damping = np.zeros(grid.nx) if damping is None else np.ascontiguousarray(damping, dtype=np.float64)
        self.nblocks = nblocks or default_blocks(grid.ny)
        self._spare: dict | None = None
        self._scratch: tuple | None = None

    def _buffers(self, s: State):
        if self._spare is None or self._spare["phi"].dtype != s.dtype or self._spare["phi"].shape != s.phi.shape:
            self._spare = {k: np.empty_like(s.phi) for k in ("phi", "ux", "uy", "vx", "vy")}
        nx, ny = s.phi.shape[1], s.phi.shape[0]
        if self._scratch is None or self._scratch[1].dtype != s.dtype or self._scratch[0].shape[2] != nx:
            self._scratch = (np.empty((self.nblocks, _NR64, nx)), np.empty((self.nblocks, _NRS, nx), s.dtype),
                             np.zeros(ny))
        return self._spare, self._scratch

    def allocated_bytes(self) -> int:
        """Bytes held by the stepper itself (spare buffers and scratch), excluding the state."""
        n = 0
        if self._spare is not None:
            n += sum(a.nbytes for a in self._spare.values())
        if self._scratch is not None:
            n += sum(a.nbytes for a in self._scratch)
        return n + self.damping.nbytes

    def _swap(self, s: State, sp: dict) -> None:
        new = (sp["phi"], sp["ux"], sp["uy"], sp["vx"], sp["vy"])
        sp["phi"], sp["ux"], sp["uy"], sp["vx"], sp["vy"] = s.phi, s.ux, s.uy, s.vx, s.vy
        s.phi, s.ux, s.uy, s.vx, s.vy = new

    def step(self, s: State, nsteps: int = 1) -> State:
        if nsteps <= 0:
            return s
        c = self.const
        left, right = self.boundaries.codes
        en, st, dg, kn = self.fns
        sp, (scr, scr_s, red) = self._buffers(s)
        if s.phi.shape != (self.grid.ny, self.grid.nx):
            raise ValueError(f"state shape {s.phi.shape} does not match the grid {self.grid.shape}")
        scale = c.spacing * c.spacing / (c.chi * c.dt)
        for n in range(nsteps):
            _sweep(en, st, dg, kn, s.phi, s.ux, s.uy, s.vx, s.vy, s.ax, s.ay,
                   sp["phi"], sp["ux"], sp["uy"], sp["vx"], sp["vy"], self.damping, left, right,
                   c.dt, c.spacing, c.kappa, c.chi, c.e_c, c.g_delta, c.j_min, n > 0, self.nblocks,
                   scr, scr_s, red)
            self._swap(s, sp)
            s.dissipated += float(red.sum()) * scale
            s.step += 1
        _finish(en, st, dg, kn, s.phi, s.ux, s.uy, s.vx, s.vy, left, right, c.dt, c.spacing, c.g_delta, c.j_min,
                self.nblocks, scr)
        return s
