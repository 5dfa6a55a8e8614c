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
# node rows of φ_c (ring of 2 unless noted): g, f (ring 3), 1/f, g', w', f'
_G1, _F1, _IF1, _DG1, _DW1, _DF1 = 0, 2, 5, 7, 9, 11
# element rows (ring of 2): e, P⁰ (4 components), g_e(φ_c) P⁰, g_e(φ_{c+1}) P⁰
_E, _P, _S2, _S1 = 13, 15, 23, 31
# node rows of φ_{c+1} (ring of 2): g, f, 1/f
_G2, _F2, _IF2 = 39, 41, 43
_NR64 = 45
# --- per-block scratch rows in the state's precision ---------------------------
# φ_{c+1} of the current row; complete v_c (rings of 3)
_PH, _VX, _VY = 0, 1, 4
_NRS = 7


@lru_cache(maxsize=None)
def _numpy_error_model(fn):
    """``fn`` (a model function) compiled from its own source with NumPy's error model."""
    return numba.njit(inline="always", error_model="numpy", nogil=True)(fn.py_func)


# --- row stages ---------------------------------------------------------------

@numba.njit(**_HELP)
def _degr_row(degr_fn, kin_fn, src, r, g_delta, out, sg, sf, sif, sdg, sdw, sdf, full):
    """g, f, 1/f (and, if ``full``, g', w', f') of φ = src[r] into rows of ``out``."""
    nx = src.shape[1]
    if full:
        for i in range(nx):
            g, dg, w, dw = degr_fn(np.float64(src[r, i]))
            f, df = kin_fn(g, dg, g_delta)
            out[sg, i] = g
            out[sf, i] = f
            out[sif, i] = 1.0 / f
            out[sdg, i] = dg
            out[sdw, i] = dw
            out[sdf, i] = df
    else:
        for i in range(nx):
            g, dg, w, dw = degr_fn(np.float64(src[r, i]))
            f, df = kin_fn(g, dg, g_delta)
            out[sg, i] = g
            out[sf, i] = f
            out[sif, i] = 1.0 / f


@numba.njit(**_HELP)
def _elem_row(energy_fn, stress_fn, ux, uy, m, inv, j_min, out, se, sp, ga, gb, ss, energy, degrade):
    """Element row m (nodes m, m+1) of u: e → out[se], P⁰ → out[sp:sp+4] and,
    if ``degrade``, g_e P⁰ → out[ss:ss+4] with g_e the corner mean of out[ga], out[gb]."""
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
        if degrade:
            ge = 0.25 * (out[ga, i] + out[ga, i + 1] + out[gb, i] + out[gb, i + 1])
            out[ss, i] = ge * Pxx
            out[ss + 1, i] = ge * Pxy
            out[ss + 2, i] = ge * Pyx
            out[ss + 3, i] = ge * Pyy


@numba.njit(**_HELP)
def _degrade_row(out, sp, ga, gb, ss):
    """out[ss:ss+4] = g_e · out[sp:sp+4], g_e the corner mean of node rows out[ga], out[gb]."""
    ne = out.shape[1] - 1
    for i in range(ne):
        ge = 0.25 * (out[ga, i] + out[ga, i + 1] + out[gb, i] + out[gb, i + 1])
        out[ss, i] = ge * out[sp, i]
        out[ss + 1, i] = ge * out[sp + 1, i]
        out[ss + 2, i] = ge * out[sp + 2, i]
        out[ss + 3, i] = ge * out[sp + 3, i]


@numba.njit(**_HELP)
def _complete_v(vpx, vpy, r, s, sl, su, sif, inv, c5, wx, rw, wy, rwy, left, right):
    """v = vp[r] + c5 ∇·S / f on node row r → wx[rw], wy[rwy]; S element rows s[sl], s[su]."""
    nx = vpx.shape[1]
    for i in range(1, nx - 1):
        dxx = s[su, i] - s[su, i - 1] + s[sl, i] - s[sl, i - 1]
        dxy = s[su + 1, i] - s[sl + 1, i] + s[su + 1, i - 1] - s[sl + 1, i - 1]
        dyx = s[su + 2, i] - s[su + 2, i - 1] + s[sl + 2, i] - s[sl + 2, i - 1]
        dyy = s[su + 3, i] - s[sl + 3, i] + s[su + 3, i - 1] - s[sl + 3, i - 1]
        fi = s[sif, i]
        wx[rw, i] = vpx[r, i] + c5 * ((dxx + dxy) * inv * fi)
        wy[rwy, i] = vpy[r, i] + c5 * ((dyx + dyy) * inv * fi)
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
def _phi_row(phi0, r, sc, el, eu, sdg, sdw, sdf, vs, rv, ph, rp, left, right,
             kappa, chidt, e_c, ih2):
    """φ_{c+1} on node row r → ph[rp] (stored precision); v_c from vs rows _VX+rv, _VY+rv."""
    nx = phi0.shape[1]
    for i in range(1, nx - 1):
        p = np.float64(phi0[r, i])
        e_node = 0.25 * (sc[el, i - 1] + sc[el, i] + sc[eu, i - 1] + sc[eu, i])
        lap = (np.float64(phi0[r, i + 1]) + np.float64(phi0[r, i - 1]) + np.float64(phi0[r + 1, i])
               + np.float64(phi0[r - 1, i]) - 4.0 * p) * ih2
        vx = np.float64(vs[_VX + rv, i])
        vy = np.float64(vs[_VY + rv, i])
        G = kappa * lap - sc[sdg, i] * e_node - sc[sdw, i] * e_c + 0.5 * sc[sdf, i] * (vx * vx + vy * vy)
        pn = p + chidt * G
        ph[rp, i] = p if pn > p else pn
    ph[rp, 0] = ph[rp, 1] if left == MIRROR else phi0[r, 0]
    ph[rp, nx - 1] = ph[rp, nx - 2] if right == MIRROR else phi0[r, nx - 1]


@numba.njit(**_HELP)
def _store_phi(ph, rp, phi0, phi1, r):
    """phi1[r] = ph[rp]; returns Σ_interior (φ_{c+1} − φ_c)², summed in a fixed order."""
    nx = phi0.shape[1]
    for i in range(nx):
        phi1[r, i] = ph[rp, i]
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    nq = (nx - 2) // 4
    for q in range(nq):
        i = 1 + 4 * q
        d0 = np.float64(ph[rp, i]) - np.float64(phi0[r, i])
        d1 = np.float64(ph[rp, i + 1]) - np.float64(phi0[r, i + 1])
        d2 = np.float64(ph[rp, i + 2]) - np.float64(phi0[r, i + 2])
        d3 = np.float64(ph[rp, i + 3]) - np.float64(phi0[r, i + 3])
        a0 += d0 * d0
        a1 += d1 * d1
        a2 += d2 * d2
        a3 += d3 * d3
    for i in range(1 + 4 * nq, nx - 1):
        d0 = np.float64(ph[rp, i]) - np.float64(phi0[r, i])
        a0 += d0 * d0
    return (a0 + a1) + (a2 + a3)


@numba.njit(**_HELP)
def _first_force_1(sc, sl, su, sf1, sf2, sif2, vs, rl, rc, ru, eta, u0, a, u1, v1, j, left, right,
                   inv, ih2, dt, idt, dt6, dt12):
    """One component of ``_first_force``: sc[sl], sc[su] are its two stress rows (∂x, ∂y parts)."""
    nx = u0.shape[1]
    for i in range(1, nx - 1):
        dx = sc[su, i] - sc[su, i - 1] + sc[sl, i] - sc[sl, i - 1]
        dy = sc[su + 1, i] - sc[sl + 1, i] + sc[su + 1, i - 1] - sc[sl + 1, i - 1]
        fx = (dx + dy) * inv
        fi = sc[sif2, i]
        rate = (sc[sf2, i] - sc[sf1, i]) * idt
        vx = np.float64(vs[rc, i])
        lx = (np.float64(vs[rc, i + 1]) + np.float64(vs[rc, i - 1]) + np.float64(vs[ru, i])
              + np.float64(vs[rl, i]) - 4.0 * vx) * ih2
        # ã − ∇·P_{c+1}/f: the part of step c's second acceleration known now
        tx = eta[i] * lx - rate * vx * fi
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
def _first_force(sc, sl, su, sf1, sf2, sif2, vs, rl, rc, ru, eta, ux0, uy0, ax, ay, ux1, uy1, vx1, vy1, j,
                 left, right, inv, ih2, dt, idt, dt6, dt12):
    """a_c, u_{c+1} and the partial Beeman sum of v_{c+1} on node row j (x, then y: two loops
    keep the number of pointers LLVM must check for overlap low enough to vectorise)."""
    _first_force_1(sc, sl, su, sf1, sf2, sif2, vs, _VX + rl, _VX + rc, _VX + ru, eta, ux0, ax, ux1, vx1, j,
                   left, right, inv, ih2, dt, idt, dt6, dt12)
    _first_force_1(sc, sl + 2, su + 2, sf1, sf2, sif2, vs, _VY + rl, _VY + rc, _VY + ru, eta, uy0, ay, uy1, vy1, j,
                   left, right, inv, ih2, dt, idt, dt6, dt12)


@numba.njit(**_HELP)
def _copy_row(src, dst, r):
    for i in range(src.shape[1]):
        dst[r, i] = src[r, i]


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
                _copy_row(src, dst, 0)
                _copy_row(src, dst, ny - 1)
            red[0] = 0.0
            red[ny - 1] = 0.0
        j0 = 1 + (b * nint) // nblocks
        j1 = 1 + ((b + 1) * nint) // nblocks
        if j0 >= j1:
            continue
        sc = scratch[b]
        ss = scratch_s[b]
        # prologue: node rows j0−2, j0−1 of φ_c; element row j0−2
        for r in range(max(j0 - 2, 0), j0):
            _degr_row(degr_fn, kin_fn, phi0, r, g_delta, sc, _G1 + r % 2, _F1 + r % 3, _IF1 + r % 2,
                      _DG1 + r % 2, _DW1 + r % 2, _DF1 + r % 2, True)
        if j0 - 2 >= 0:
            m = j0 - 2
            if second:
                _elem_row(energy_fn, stress_fn, ux0, uy0, m, inv, j_min, sc, _E + m % 2, _P + 4 * (m % 2),
                          _G1 + m % 2, _G1 + (m + 1) % 2, _S2 + 4 * (m % 2), True, True)
            else:
                _elem_row(energy_fn, stress_fn, ux0, uy0, m, inv, j_min, sc, _E + m % 2, _P + 4 * (m % 2),
                          _G1 + m % 2, _G1 + (m + 1) % 2, _S2 + 4 * (m % 2), True, False)
        for k in range(j0 - 1, j1 + 1):
            # 1. node row k+1 of φ_c, element row k of u_c
            if k + 1 <= ny - 1:
                r = k + 1
                _degr_row(degr_fn, kin_fn, phi0, r, g_delta, sc, _G1 + r % 2, _F1 + r % 3, _IF1 + r % 2,
                          _DG1 + r % 2, _DW1 + r % 2, _DF1 + r % 2, True)
            if k <= ny - 2:
                if second:
                    _elem_row(energy_fn, stress_fn, ux0, uy0, k, inv, j_min, sc, _E + k % 2, _P + 4 * (k % 2),
                              _G1 + k % 2, _G1 + (k + 1) % 2, _S2 + 4 * (k % 2), True, True)
                else:
                    _elem_row(energy_fn, stress_fn, ux0, uy0, k, inv, j_min, sc, _E + k % 2, _P + 4 * (k % 2),
                              _G1 + k % 2, _G1 + (k + 1) % 2, _S2 + 4 * (k % 2), True, False)
            # 2. complete v_c on node row k
            rv = k % 3
            if second and k >= 1 and k <= ny - 2:
                _complete_v(vx0, vy0, k, sc, _S2 + 4 * ((k - 1) % 2), _S2 + 4 * (k % 2), _IF1 + k % 2,
                            inv, c5, ss, _VX + rv, ss, _VY + rv, left, right)
            else:
                for i in range(nx):
                    ss[_VX + rv, i] = vx0[k, i]
                    ss[_VY + rv, i] = vy0[k, i]
            # 3. φ_{c+1} on node row k
            if k >= 1 and k <= ny - 2:
                _phi_row(phi0, k, sc, _E + (k - 1) % 2, _E + k % 2, _DG1 + k % 2, _DW1 + k % 2, _DF1 + k % 2,
                         ss, rv, ss, _PH, left, right, kappa, chidt, e_c, ih2)
                if k >= j0 and k < j1:
                    red[k] = _store_phi(ss, _PH, phi0, phi1, k)
            else:
                for i in range(nx):
                    ss[_PH, i] = phi0[k, i]
            _degr_row(degr_fn, kin_fn, ss, _PH, g_delta, sc, _G2 + k % 2, _F2 + k % 2, _IF2 + k % 2,
                      0, 0, 0, False)
            # 4. element row k−1 degraded with g_e(φ_{c+1})
            if k >= j0:
                m = k - 1
                _degrade_row(sc, _P + 4 * (m % 2), _G2 + m % 2, _G2 + k % 2, _S1 + 4 * (m % 2))
            # 5. node row k−1: first force, a_c, u_{c+1}, partial v_{c+1}
            if k >= j0 + 1:
                j = k - 1
                _first_force(sc, _S1 + 4 * ((j - 1) % 2), _S1 + 4 * (j % 2), _F1 + j % 3, _F2 + j % 2,
                             _IF2 + j % 2, ss, (j - 1) % 3, j % 3, (j + 1) % 3, eta, ux0, uy0, ax, ay,
                             ux1, uy1, vx1, vy1, j, left, right, inv, ih2, dt, idt, dt6, dt12)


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
        _degr_row(degr_fn, kin_fn, phi, j0 - 1, g_delta, sc, _G1 + (j0 - 1) % 2, _F1, _IF1 + (j0 - 1) % 2,
                  0, 0, 0, False)
        for r in range(j0, j1 + 1):
            _degr_row(degr_fn, kin_fn, phi, r, g_delta, sc, _G1 + r % 2, _F1, _IF1 + r % 2, 0, 0, 0, False)
            m = r - 1
            _elem_row(energy_fn, stress_fn, ux, uy, m, inv, j_min, sc, _E, _P + 4 * (m % 2),
                      _G1 + m % 2, _G1 + r % 2, _S2 + 4 * (m % 2), False, True)
            if r >= j0 + 1:
                j = r - 1
                _complete_v(vx, vy, j, sc, _S2 + 4 * ((j - 1) % 2), _S2 + 4 * (j % 2), _IF1 + j % 2,
                            inv, c5, vx, j, vy, j, left, right)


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
