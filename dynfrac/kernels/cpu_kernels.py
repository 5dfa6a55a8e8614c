"""CPU kernels: the fused, parallel Numba loops of the ``cpu`` backend (see ``dynfrac.kernels.cpu``).

This module is a template. The pointwise physics it calls — ``energy_fn``, ``stress_fn`` (the strain
energy and its stress), ``degr_fn`` (g, g′, w, w′), ``kin_fn`` (f, f′) — are module globals that
``dynfrac.kernels.cache`` binds, per physics combination, in a generated copy of this file; that copy
is compiled with ``cache=True``, so Numba keeps the machine code on disk and a second process loads it
instead of compiling (the physics are called as globals, not passed as arguments: dispatcher
arguments cannot be cached). Do not call these kernels from this module itself.
"""
from __future__ import annotations

import numba
import numpy as np
from numba import prange

from .common import MIRROR, PHI_BAND_TOL
from .stencil import beeman_u, beeman_v, column_rule, corner_F, phi_euler, phi_rate, released_local

#: bound in the generated module (``dynfrac.kernels.cache.kernel_module``)
energy_fn = stress_fn = degr_fn = kin_fn = None

_OPTS = dict(parallel=True, nogil=True, error_model="numpy")
_HELP = dict(nogil=True, error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)

# --- per-block scratch rows (``scratch``, in the state's precision) ------------
# L = the step's sub-step lag (k − 1 with k φ sub-steps on a band, else 0); rings of depth given in brackets.
# node rows of φ_c [2]: g, 5Δt/(12 f); element rows: g_e(φ_c), g_e(φ_{c+1}) [2]
_G1, _IF1, _GE1, _GE2 = 0, 2, 4, 6
# node rows of φ_{c+1} [2]: g, 1/f, (f(φ_{c+1}) − f(φ_c))/(Δt f(φ_{c+1}))
_G2, _IF2, _RF = 8, 10, 12
# node row: η∇²v_c (x, y); the local part of the energy the φ update of the row just updated released
# (``_phi_row``, summed with the gradient part by ``_booked_row``)
_LX, _LY, _GR = 14, 15, 16
# element rows: the stress combinations Q [L + 3] (4 rows each, see ``_elem_row``) from _Q, then e [L + 2]
_Q = 17
# --- per-block scratch rows (``scratch_s``, in the state's precision) ----------
# φ_{c+1} of a halo row; from _VX: complete v_c, x then y [L + 3 each]; then the band's φ after
# sub-step s = 1 … L [3 each]
_PH, _VX = 0, 1


def scratch_rows(lag: int) -> tuple[int, int]:
    """Rows of ``scratch`` and ``scratch_s`` per block for sub-step lags up to ``lag``."""
    return _Q + 4 * (lag + 3) + lag + 2, _VX + 2 * (lag + 3) + 3 * lag


# --- row stages ---------------------------------------------------------------
# Each is one loop over a row, written so that LLVM vectorises it: no branches
# but selects, and few enough distinct rows (pointers) that the overlap checks
# LLVM must emit stay under its limit.

@numba.njit(**_HELP)
def _g_row(phi, r, g_delta, out, sg, sif, c):
    """g and c/f of φ = phi[r] into out[sg], out[sif]."""
    for i in range(phi.shape[1]):
        g, dg, w, dw = degr_fn(np.float64(phi[r, i]))
        f, df = kin_fn(g, dg, g_delta)
        out[sg, i] = g
        out[sif, i] = c / f


@numba.njit(**_HELP)
def _elem_row(ux, uy, phi, m, inv, j_min, g_delta, c5, out, se, sq,
              sga, sgb, sif, sge, energy, degr):
    """Element row m (nodes m, m+1) of u.

    out[sq:sq+4] = (Pxx ± Pxy, Pyx ± Pyy) of P⁰ (the divergence at a node is then
    four products, see ``_div``); if ``energy``, e → out[se]. If ``degr``, also
    g and 5Δt/12f of φ = phi[m+1] → out[sgb], out[sif], and g_e/(2Δ) → out[sge],
    with g_e the corner mean of g on node rows out[sga] (row m, given) and out[sgb].
    """
    ne = ux.shape[1] - 1
    ginv = 0.25 * inv
    r = m + 1
    gprev = 0.0
    if degr:
        g, dg, w, dw = degr_fn(np.float64(phi[r, 0]))
        f, df = kin_fn(g, dg, g_delta)
        out[sgb, 0] = g
        out[sif, 0] = c5 / f
        gprev = g
    for i in range(ne):
        Fxx, Fxy, Fyx, Fyy = corner_F(  # corners: lower row m (left, right), upper row m + 1
            np.float64(ux[m, i]), np.float64(ux[m, i + 1]), np.float64(ux[m + 1, i]), np.float64(ux[m + 1, i + 1]),
            np.float64(uy[m, i]), np.float64(uy[m, i + 1]), np.float64(uy[m + 1, i]), np.float64(uy[m + 1, i + 1]),
            inv)
        if energy:
            out[se, i] = energy_fn(Fxx, Fxy, Fyx, Fyy, j_min)
        Pxx, Pxy, Pyx, Pyy = stress_fn(Fxx, Fxy, Fyx, Fyy, j_min)
        out[sq, i] = Pxx + Pxy
        out[sq + 1, i] = Pxx - Pxy
        out[sq + 2, i] = Pyx + Pyy
        out[sq + 3, i] = Pyx - Pyy
        if degr:
            g, dg, w, dw = degr_fn(np.float64(phi[r, i + 1]))
            f, df = kin_fn(g, dg, g_delta)
            out[sgb, i + 1] = g
            out[sif, i + 1] = c5 / f
            out[sge, i] = ginv * (out[sga, i] + out[sga, i + 1] + gprev + g)
            gprev = g


@numba.njit(**_HELP)
def _ge_row(out, sga, sgb, sge, nx, inv):
    """out[sge] = g_e/(2Δ), g_e the corner mean of g on node rows out[sga], out[sgb] (one element row)."""
    ginv = 0.25 * inv
    for i in range(nx - 1):
        out[sge, i] = ginv * (out[sga, i] + out[sga, i + 1] + out[sgb, i] + out[sgb, i + 1])


@numba.njit(inline="always")
def _div(s, ql, qu, gl, gu, i):
    """One component of ∇·(g_e P⁰) at node i between element rows l (below) and u (above).

    With Q± = P_·x ± P_·y in rows q, q+1 and g_e/(2Δ) in rows g: the four
    elements contribute +g Q⁺ (upper right), −g Q⁻ (upper left), +g Q⁻ (lower
    right), −g Q⁺ (lower left) — Eq. (A.10) regrouped.
    """
    return (s[gu, i] * s[qu, i] - s[gu, i - 1] * s[qu + 1, i - 1]) + \
        (s[gl, i] * s[ql + 1, i] - s[gl, i - 1] * s[ql, i - 1])


@numba.njit(**_HELP)
def _complete_v(vpx, vpy, r, s, ql, qu, gl, gu, sif, wx, rw, wy, rwy, left, right):
    """v_c on node row r → wx[rw], wy[rwy] (stored precision): the partial Beeman sum vp[r]
    plus 5Δt/12 ∇·(g_e P⁰)/f (s[sif] holds 5Δt/12f), boundary columns by their rule."""
    nx = vpx.shape[1]
    for i in range(1, nx - 1):
        fi = s[sif, i]
        wx[rw, i] = vpx[r, i] + _div(s, ql, qu, gl, gu, i) * fi
        wy[rwy, i] = vpy[r, i] + _div(s, ql + 2, qu + 2, gl, gu, i) * fi
    lm, rm, k = left == MIRROR, right == MIRROR, nx - 1
    wx[rw, 0] = column_rule(lm, wx[rw, 1], vpx[r, 0])
    wy[rwy, 0] = column_rule(lm, wy[rwy, 1], vpy[r, 0])
    wx[rw, k] = column_rule(rm, wx[rw, k - 1], vpx[r, k])
    wy[rwy, k] = column_rule(rm, wy[rwy, k - 1], vpy[r, k])


@numba.njit(**_HELP)
def _damping_row(vs, vxo, vyo, rl, rc, ru, etas, spans, sc, slx, sly):
    """η∇²v on the node row held in ring slot rc of vs (rl below, ru above; x rows from vxo, y rows
    from vyo) → sc[slx], sc[sly]; ``etas`` is η/Δ² per column, evaluated on the column spans [a, b) of
    ``spans`` only (those with η ≠ 0; the rows hold zeros elsewhere)."""
    for s in range(spans.shape[0]):
        a, b = spans[s, 0], spans[s, 1]
        _damping_span(vs, vxo + rl, vxo + rc, vxo + ru, etas, a, b, sc, slx)
        _damping_span(vs, vyo + rl, vyo + rc, vyo + ru, etas, a, b, sc, sly)


@numba.njit(**_HELP)
def _damping_span(vs, rl, rc, ru, etas, a, b, sc, sl):
    """One component of ``_damping_row`` on columns [a, b) (one store stream: vectorises)."""
    for i in range(a, b):
        v = np.float64(vs[rc, i])
        sc[sl, i] = etas[i] * (np.float64(vs[rc, i + 1]) + np.float64(vs[rc, i - 1]) + np.float64(vs[ru, i])
                               + np.float64(vs[rl, i]) - 4.0 * v)


@numba.njit(inline="always")
def _level(phi0, ss, lvo, s, q, ja, jb):
    """Where node row q's φ after s sub-steps is: (array, row) — φ_c itself for s = 0 and for rows outside
    the band [ja, jb) (held), else slot q mod 3 of sub-step s's ring in ss (rows from lvo)."""
    if s == 0 or q < ja or q >= jb:
        return phi0, q
    return ss, lvo + 3 * (s - 1) + q % 3


@numba.njit(**_HELP)
def _sub_row(pb, rb, pc, rc, pa, ra, dst, rd, sc, el, eu, vs, rvx, rvy, kappa, chidt, e_c, g_delta, ih2,
             left, right, nx):
    """One forward-Euler φ sub-step (u_c, v_c frozen; irreversibility, φ ≥ 0) of a band row, from φ of
    that row in pc[rc] and of the rows below and above in pb[rb], pa[ra] → dst[rd] (stored precision);
    e at the nodes from element rows sc[el], sc[eu], v_c from vs[rvx], vs[rvy]; ``chidt`` = χΔt/k; ``nx``
    the grid's columns (the scratch rows are longer)."""
    for i in range(1, nx - 1):
        p = np.float64(pc[rc, i])
        g0, dg0, w0, dw0 = degr_fn(p)
        f0, df0 = kin_fn(g0, dg0, g_delta)
        e_node = 0.25 * (sc[el, i - 1] + sc[el, i] + sc[eu, i - 1] + sc[eu, i])
        lap = (np.float64(pc[rc, i + 1]) + np.float64(pc[rc, i - 1]) + np.float64(pa[ra, i])
               + np.float64(pb[rb, i]) - 4.0 * p) * ih2
        vx = np.float64(vs[rvx, i])
        vy = np.float64(vs[rvy, i])
        dst[rd, i] = phi_euler(p, chidt, phi_rate(kappa, lap, dg0, e_node, dw0, e_c, df0, vx * vx + vy * vy))
    dst[rd, 0] = column_rule(left == MIRROR, dst[rd, 1], pc[rc, 0])
    dst[rd, nx - 1] = column_rule(right == MIRROR, dst[rd, nx - 2], pc[rc, nx - 1])


@numba.njit(**_HELP)
def _phi_row(phi0, r, pb, rb, pc, rc, pa, ra, twosrc, sc, el, eu, vs, rvx, rvy, dst, rd, sgl, sg2, sif2, srf,
             sge, left, right, kap, chidt, e_c, g_delta, ih2, idt, inv):
    """φ_{c+1} on node row r → dst[rd] (stored precision), and g, 1/f, rate/f of it → sc rows;
    also g_e/(2Δ) of element row r−1 → sc[sge] (node row r−1's g in sc[sgl]) and the local part of the
    released energy, −Δg e − Δw e_c + ½|v|² f0 (f − f0)/f (``reference.booked_dissipation``) → sc[_GR].
    The step is taken from φ of rows r − 1, r, r + 1 in pb[rb], pc[rc], pa[ra]: φ_c (``twosrc`` false) or,
    on a sub-stepped band, φ after k − 1 sub-steps (this is then the k-th, ``chidt`` = χΔt/k); ``kap`` is
    κ, or 0 off the band when the step sub-steps one (``reference.phi_band``)."""
    nx = phi0.shape[1]
    ginv = 0.25 * inv
    gprev = 0.0
    for i in range(1, nx - 1):
        p0 = np.float64(phi0[r, i])
        g0, dg0, w0, dw0 = degr_fn(p0)
        f0, df0 = kin_fn(g0, dg0, g_delta)
        if twosrc:
            p = np.float64(pc[rc, i])
            gs, dgs, ws, dws = degr_fn(p)
            fs, dfs = kin_fn(gs, dgs, g_delta)
        else:
            p, dgs, dws, dfs = p0, dg0, dw0, df0
        e_node = 0.25 * (sc[el, i - 1] + sc[el, i] + sc[eu, i - 1] + sc[eu, i])
        lap = (np.float64(pc[rc, i + 1]) + np.float64(pc[rc, i - 1]) + np.float64(pa[ra, i])
               + np.float64(pb[rb, i]) - 4.0 * p) * ih2
        vx = np.float64(vs[rvx, i])
        vy = np.float64(vs[rvy, i])
        v2 = vx * vx + vy * vy
        dst[rd, i] = phi_euler(p, chidt, phi_rate(kap, lap, dgs, e_node, dws, e_c, dfs, v2))
        g, dg, w, dw = degr_fn(np.float64(dst[rd, i]))
        f, df = kin_fn(g, dg, g_delta)
        fi = 1.0 / f
        sc[_GR, i] = released_local(g0, g, w0, w, f0, fi, f, e_node, e_c, v2)
        sc[sg2, i] = g
        sc[sif2, i] = fi
        sc[srf, i] = (f - f0) * idt * fi
        # element i−1: its upper-right node's g is this iteration's, the upper-left one the
        # last iteration's (element 0, whose upper-left node is a boundary node, is redone below)
        sc[sge, i - 1] = ginv * (sc[sgl, i - 1] + sc[sgl, i] + gprev + g)
        gprev = g
    dst[rd, 0] = column_rule(left == MIRROR, dst[rd, 1], phi0[r, 0])
    dst[rd, nx - 1] = column_rule(right == MIRROR, dst[rd, nx - 2], phi0[r, nx - 1])
    for i in (0, nx - 1):
        g, dg, w, dw = degr_fn(np.float64(dst[rd, i]))
        sc[sg2, i] = g
    for i in (0, nx - 2):
        sc[sge, i] = ginv * (sc[sgl, i] + sc[sgl, i + 1] + sc[sg2, i] + sc[sg2, i + 1])


@numba.njit(fastmath={"reassoc"}, **_HELP)
def _booked_row(phi0, r, p1, rp, b1, rb, top, sc, hk):
    """The energy the φ update of node row r released (Δ² aside, ``reference.booked_dissipation``): the local
    parts in sc[_GR] summed, less hk = ½κ/Δ² times the change of Σ(φ_a − φ_b)² over the row's edges — its
    horizontal edges, the vertical ones to row r − 1 (interior columns) and, for the last interior row
    (``top``), those to the held row r + 1. φ_{c+1} of row r is p1[rp], of row r − 1 b1[rb]; held rows keep
    φ_c. A vectorised sum (reassociated, in an order that depends only on the row length, so every block
    computes a row's sum identically)."""
    nx = phi0.shape[1]
    s = 0.0
    for i in range(1, nx - 1):
        s += sc[_GR, i]
    e = 0.0
    for i in range(nx - 1):
        d1 = np.float64(p1[rp, i + 1]) - np.float64(p1[rp, i])
        d0 = np.float64(phi0[r, i + 1]) - np.float64(phi0[r, i])
        e += d1 * d1 - d0 * d0
    for i in range(1, nx - 1):
        d1 = np.float64(p1[rp, i]) - np.float64(b1[rb, i])
        d0 = np.float64(phi0[r, i]) - np.float64(phi0[r - 1, i])
        e += d1 * d1 - d0 * d0
    if top:
        for i in range(1, nx - 1):
            d1 = np.float64(phi0[r + 1, i]) - np.float64(p1[rp, i])
            d0 = np.float64(phi0[r + 1, i]) - np.float64(phi0[r, i])
            e += d1 * d1 - d0 * d0
    return s - hk * e


@numba.njit(fastmath={"nnan", "reassoc"}, **_HELP)
def _row_min(a, r):
    """min of row r of a (all columns), for the next step's sub-stepped band."""
    m = 1.0
    for i in range(a.shape[1]):
        v = np.float64(a[r, i])
        m = v if v < m else m
    return m


@numba.njit(inline="always", error_model="numpy")  # (inlined: in place, u0 is u1 to LLVM, see ``_sweep``)
def _first_force(sc, ql, qu, gl, gu, sif2, srf, vs, rvx, rvy, ux0, uy0, ax, ay, ux1, uy1, vx1, vy1, j, jd, left,
                 right, dt, dt6, dt12):
    """Node row j: a_c (first force) → a[j] (in place), u_{c+1} → u1[jd], the partial Beeman sum of v_{c+1}
    → v1[jd] (v_c in vs[rvx], vs[rvy]; u_c from u0[j])."""
    nx = ux0.shape[1]
    for i in range(1, nx - 1):
        fi = sc[sif2, i]
        rf = sc[srf, i]
        vx = np.float64(vs[rvx, i])
        vy = np.float64(vs[rvy, i])
        # ã − ∇·(g_e P⁰(u_{c+1}))/f: the part of step c's second acceleration known now
        tx = sc[_LX, i] - rf * vx
        ty = sc[_LY, i] - rf * vy
        anx = _div(sc, ql, qu, gl, gu, i) * fi + tx
        any_ = _div(sc, ql + 2, qu + 2, gl, gu, i) * fi + ty
        apx = np.float64(ax[j, i])
        apy = np.float64(ay[j, i])
        ux1[jd, i] = beeman_u(np.float64(ux0[j, i]), vx, anx, apx, dt, dt6)
        uy1[jd, i] = beeman_u(np.float64(uy0[j, i]), vy, any_, apy, dt, dt6)
        vx1[jd, i] = beeman_v(vx, tx, anx, apx, dt12)  # ã's ∇·P(u_{c+1}) part: next sweep's _complete_v
        vy1[jd, i] = beeman_v(vy, ty, any_, apy, dt12)
        ax[j, i] = anx
        ay[j, i] = any_
    for c, n, m in ((0, 1, left == MIRROR), (nx - 1, nx - 2, right == MIRROR)):  # column c, its neighbour n
        ux1[jd, c] = column_rule(m, ux1[jd, n], ux0[j, c])
        uy1[jd, c] = column_rule(m, uy1[jd, n], uy0[j, c])
        vx1[jd, c] = column_rule(m, vx1[jd, n], vs[rvx, c])
        vy1[jd, c] = column_rule(m, vy1[jd, n], vs[rvy, c])
        ax[j, c] = column_rule(m, ax[j, n], ax[j, c])
        ay[j, c] = column_rule(m, ay[j, n], ay[j, c])


@numba.njit(**_HELP)
def _band_rows(rmin, sub_on):
    """The sub-stepped node rows [ja, jb) from the row minima of φ (``common.band_from_row_minima``'s rule:
    every interior row within one row of a row whose minimum is below 1 − PHI_BAND_TOL); (0, 0) when
    there is none or the step does not sub-step."""
    ny = rmin.shape[0]
    lo, hi = -1, -1
    if sub_on:
        for r in range(ny):
            if rmin[r] < 1.0 - PHI_BAND_TOL:
                if lo < 0:
                    lo = r
                hi = r
    if lo < 0:
        return 0, 0
    ja, jb = max(1, lo - 1), min(ny - 1, hi + 2)
    return (ja, jb) if ja < jb else (0, 0)


@numba.njit(**_HELP)
def _edge_slot(j, j0, j1, nedge, nblocks):
    """The slot of block row j in the block's deferred rows (``_sweep``): 0 … nedge − 1 for the first nedge rows
    of [j0, j1), nedge … 2 nedge − 1 for the last nedge, −1 for the rows between (and with one block)."""
    if nblocks <= 1:
        return -1
    if j < j0 + nedge:
        return j - j0
    if j >= j1 - nedge:
        return nedge + j - (j1 - nedge)
    return -1


@numba.njit(**_HELP)
def _copy_row(src, r, dst, rd):
    for i in range(src.shape[1]):
        dst[rd, i] = src[r, i]


# --- intact rows ---------------------------------------------------------------
# Where φ_c = 1 on a node row and its two neighbours (every column), g, f and the element g_e there are
# their values at φ = 1, and — when the φ rate there cannot be negative — φ stays exactly 1. The sweep
# then writes those constants instead of evaluating the degradation per node: the same bits as the
# general stages (the constants come from the same functions, and sums of equal terms are formed in the
# same order), a fraction of the arithmetic. Far from the crack this is every row.

@numba.njit(**_HELP)
def _intact_rates(dg1, dw1, df1, e_c):
    """(mode, bound) of the φ = 1 rate G = κ∇²φ − g′(1)e − w′(1)e_c + ½f′(1)|v|² at a node whose
    five-point neighbourhood is 1 (∇²φ = 0 exactly), from g′(1), w′(1), f′(1): mode 0 — G ≥ 0 whatever e
    and v (KKL: g′(1) = w′(1) = f′(1) = 0), 1 — G ≥ 0 where e ≤ bound (e.g. the modified set: e ≤ e_c/4,
    less a relative 1e-12 for the rounding of e's corner mean), 2 — never assumed."""
    if not (dw1 <= 0.0 and df1 >= 0.0 and dg1 >= 0.0):
        return 2, 0.0
    if dg1 == 0.0:
        return 0, 0.0
    return 1, (-dw1 * e_c / dg1) * (1.0 - 1e-12)


@numba.njit(**_HELP)
def _stays_intact(rc0, q, ja, jb):
    """Node row q is intact: an interior row off the sub-stepped band [ja, jb) with φ_c = 1 on it and both
    neighbours (its φ update takes the constants of φ = 1 whatever e is in mode 0 of ``_intact_rates``, where
    e ≤ the bound in mode 1)."""
    ny = rc0.shape[0]
    return (q >= 1 and q <= ny - 2 and not (q >= ja and q < jb)
            and rc0[q - 1] == 1.0 and rc0[q] == 1.0 and rc0[q + 1] == 1.0)


@numba.njit(**_HELP)
def _rows_exceed(a, r1, r2, n, bound):
    """How many of rows r1, r2 of a (columns 0 … n−1) are not ≤ bound (NaN counts): an integer sum, which
    vectorises (a running max is a chain of dependent selects, ≈ 2 ns per node-step here)."""
    c = 0
    for i in range(n):
        c += (not (np.float64(a[r1, i]) <= bound)) + (not (np.float64(a[r2, i]) <= bound))
    return c


@numba.njit(**_HELP)
def _intact_g_row(out, sga, sgb, sif, sge, g1, cf1, ginv, nx):
    """``_elem_row``'s degradation part where node row m+1 is intact: g(1) → out[sgb], c/f(1) → out[sif]
    (cf1 = c/f(1), formed as there), g_e/(2Δ) of the element row from node row m's g in out[sga]."""
    for i in range(nx):
        out[sgb, i] = g1
        out[sif, i] = cf1
    for i in range(nx - 1):
        out[sge, i] = ginv * (out[sga, i] + out[sga, i + 1] + g1 + g1)


@numba.njit(**_HELP)
def _intact_phi_row(dst, rd, sc, sgl, sg2, sif2, srf, sge, g1, fi1, ginv, nx):
    """``_phi_row`` on an intact node row whose φ stays 1: φ_{c+1} = 1 → dst[rd], g(1), 1/f(1) and a zero
    rate/f → sc rows, a zero released energy → sc[_GR], g_e/(2Δ) of element row r−1 from node row r−1's g
    in sc[sgl]."""
    for i in range(nx):
        dst[rd, i] = 1.0
        sc[sg2, i] = g1
        sc[sif2, i] = fi1
        sc[srf, i] = 0.0
        sc[_GR, i] = 0.0
    for i in range(nx - 1):
        sc[sge, i] = ginv * (sc[sgl, i] + sc[sgl, i + 1] + g1 + g1)


# --- sweeps -------------------------------------------------------------------

@numba.njit(**_OPTS)
def _sweep(phi0, ux0, uy0, vx0, vy0, ax, ay, phi1,
           etas, spans, cst, second, nblocks, scratch, scratch_s, red, k_sub, rmin, sub_on, intact, fast, dfr):
    """One sweep: (φ_c, u_c, v_c partial if ``second`` else complete, a_{c−1})
    → (φ_{c+1} in phi1; u_{c+1}, v_{c+1} partial and a_c in place); red[r] = the energy row r's φ update released
    (``_booked_row``, Δ² aside); rmin[r]: min_row φ_c on entry, min_row φ_{c+1} on exit. With ``sub_on``
    the band's node rows [ja, jb) (``_band_rows`` of rmin) take ``k_sub`` forward-Euler φ sub-steps (u_c,
    v_c frozen), in the sweep itself: sub-step s of row k − s + 1 at row k, so the stages
    that need φ_{c+1} run L = k_sub − 1 rows behind the element rows (the sub-step lag; each block starts up
    to L rows early where the band crosses its lower edge, and evaluates the band's rows up to L above its
    upper one). With ``sub_on`` the rows outside the band take one step without κ∇²φ. With ``intact``,
    rows where φ_c = 1 on the row and both neighbours take the constants of φ = 1 (``_intact_phi_row``,
    ``_intact_g_row``; the same bits); fast[r] = 1 for the block rows whose φ update did. ``cst``: the
    step's scalars (``StepConstants.array``).

    u and v are updated in place (no write-allocate traffic of fresh arrays; the first force reads and writes
    the same array, which LLVM vectorises without an overlap check). A block reads u_c, v_c of up to L + 2
    rows beyond each edge of its own rows, so the L + 2 rows at each edge of a block, which its neighbours
    read, are written to the block's slots of ``dfr`` (4 fields × 2(L + 2) rows × nx, per block) and copied
    into place after every block has finished (a second parallel loop)."""
    dt, h, kappa, chi, e_c, g_delta, j_min = cst[0], cst[1], cst[2], cst[3], cst[4], cst[5], cst[6]
    left, right = int(cst[7]), int(cst[8])
    ny, nx = phi0.shape
    nint = ny - 2
    inv = 0.5 / h
    ih2 = 1.0 / (h * h)
    chidt = chi * dt
    chidt_k = chidt / k_sub
    idt = 1.0 / dt
    dt6 = dt * dt / 6.0
    dt12 = dt / 12.0
    c5 = 5.0 * dt / 12.0
    hk = 0.5 * kappa * ih2
    ja, jb = _band_rows(rmin, sub_on)
    rc0 = rmin.copy()  # min_row φ_c, for the intact rows (the blocks overwrite rmin with φ_{c+1}'s)
    g1, dg1, w1, dw1 = degr_fn(1.0)
    f1, df1 = kin_fn(g1, dg1, g_delta)
    cf1 = c5 / f1
    fi1 = 1.0 / f1
    imode, ebound = _intact_rates(dg1, dw1, df1, e_c)
    if not intact:
        imode = 2
    ginv4 = 0.25 * inv
    lag = k_sub - 1 if ja < jb else 0
    nedge = lag + 2  # rows at each block edge that the neighbouring block reads (u_c, v_c): deferred
    nq = lag + 3  # ring depths: Q and v_c (element / node rows)
    ne = lag + 2  # e (element rows)
    eo = _Q + 4 * nq
    vyo = _VX + nq
    lvo = _VX + 2 * nq
    kap_off = 0.0 if sub_on else kappa
    for b in prange(nblocks):
        if b == 0:
            _copy_row(phi0, 0, phi1, 0)
            _copy_row(phi0, ny - 1, phi1, ny - 1)
            red[0] = 0.0
            red[ny - 1] = 0.0
            rmin[0] = _row_min(phi1, 0)
            rmin[ny - 1] = _row_min(phi1, ny - 1)
        j0 = 1 + (b * nint) // nblocks
        j1 = 1 + ((b + 1) * nint) // nblocks
        if j0 >= j1:
            continue
        sc = scratch[b]
        ss = scratch_s[b]
        lastfast = False
        for i in range(nx):
            sc[_LX, i] = 0.0
            sc[_LY, i] = 0.0
        # first row: j0 − 1 (the halo row whose φ_{c+1} the block needs), or up to L rows below it where
        # band rows there feed its sub-steps
        k0 = j0 - 1
        if lag > 0 and ja <= j0 - 2 and jb > j0 - 1 - lag:
            k0 = max(ja, j0 - 1 - lag)
        # prologue: g(φ_c) on node rows k0−1, k0; element row k0−1. (g(φ_c) and g_e(φ_c) are only
        # used by the second force, i.e. when ``second``; computing them always keeps one code path.)
        if k0 - 1 >= 0:
            m = k0 - 1
            _g_row(phi0, m, g_delta, sc, _G1 + m % 2, _IF1 + m % 2, c5)
            _elem_row(ux0, uy0, phi0, m, inv, j_min, g_delta, c5, sc,
                      eo + m % ne, _Q + 4 * (m % nq), _G1 + m % 2, _G1 + (m + 1) % 2, _IF1 + (m + 1) % 2,
                      _GE1 + m % 2, True, True)
        else:
            _g_row(phi0, 0, g_delta, sc, _G1, _IF1, c5)
        for k in range(k0, j1 + lag + 1):
            rv = k % nq
            if k <= j1 or k < jb:  # (above j1 only the band's rows, for their sub-steps)
                # 1. e, P⁰ of element row k, g(φ_c) on node row k+1, g_e(φ_c) of element row k
                if k <= ny - 2:
                    g_intact = intact and rc0[k + 1] == 1.0
                    # e of element row k is read by the φ updates of node rows k and k + 1 only: not
                    # needed where both take the intact constants whatever e is
                    need_e = not (imode == 0 and (k == 0 or _stays_intact(rc0, k, ja, jb))
                                  and (k + 1 == ny - 1 or _stays_intact(rc0, k + 1, ja, jb)))
                    # (the flags as literals, one call each: a runtime flag inside the row loop costs ~1.4×)
                    se, sq = eo + k % ne, _Q + 4 * (k % nq)
                    sga, sgb, sif, sge = _G1 + k % 2, _G1 + (k + 1) % 2, _IF1 + (k + 1) % 2, _GE1 + k % 2
                    if g_intact:
                        if need_e:
                            _elem_row(ux0, uy0, phi0, k, inv, j_min, g_delta, c5, sc, se, sq, sga, sgb, sif, sge,
                                      True, False)
                        else:
                            _elem_row(ux0, uy0, phi0, k, inv, j_min, g_delta, c5, sc, se, sq, sga, sgb, sif, sge,
                                      False, False)
                        _intact_g_row(sc, sga, sgb, sif, sge, g1, cf1, ginv4, nx)
                    else:
                        if need_e:
                            _elem_row(ux0, uy0, phi0, k, inv, j_min, g_delta, c5, sc, se, sq, sga, sgb, sif, sge,
                                      True, True)
                        else:
                            _elem_row(ux0, uy0, phi0, k, inv, j_min, g_delta, c5, sc, se, sq, sga, sgb, sif, sge,
                                      False, True)
                # 2. complete v_c on node row k
                if second and k >= 1 and k <= ny - 2:
                    _complete_v(vx0, vy0, k, sc, _Q + 4 * ((k - 1) % nq), _Q + 4 * rv, _GE1 + (k - 1) % 2,
                                _GE1 + k % 2, _IF1 + k % 2, ss, _VX + rv, ss, vyo + rv, left, right)
                else:
                    _copy_row(vx0, k, ss, _VX + rv)
                    _copy_row(vy0, k, ss, vyo + rv)
            # 3a. the band's sub-steps 1 … L: sub-step s on node row r = k − s + 1 (all of the band's rows
            # when the block starts at or below it, else those from row k0 + s − 1 up)
            for s in range(1, lag + 1):
                r = k - s + 1
                if r >= ja and r < jb and (k0 <= ja or r >= k0 + s - 1):
                    pb, rb = _level(phi0, ss, lvo, s - 1, r - 1, ja, jb)
                    pc, rc = _level(phi0, ss, lvo, s - 1, r, ja, jb)
                    pa, ra = _level(phi0, ss, lvo, s - 1, r + 1, ja, jb)
                    _sub_row(pb, rb, pc, rc, pa, ra, ss, lvo + 3 * (s - 1) + r % 3, sc, eo + (r - 1) % ne,
                             eo + r % ne, ss, _VX + r % nq, vyo + r % nq, kappa, chidt_k, e_c, g_delta, ih2,
                             left, right, nx)
            # 3b. φ_{c+1} on node row q = k − L (the last sub-step on the band, one step elsewhere), with g,
            # 1/f and rate/f of it; g_e(φ_{c+1}) of element row q−1
            q = k - lag
            if q < j0 - 1:
                lastfast = False
                continue
            if q >= 1 and q <= ny - 2:
                own = q >= j0 and q < j1
                dst, rd = (phi1, q) if own else (ss, _PH)
                inband = q >= ja and q < jb
                lq = lag if inband else 0  # (off the band: one step from φ_c)
                pb, rb = _level(phi0, ss, lvo, lq, q - 1, ja, jb)
                pc, rc = _level(phi0, ss, lvo, lq, q, ja, jb)
                pa, ra = _level(phi0, ss, lvo, lq, q + 1, ja, jb)
                # (at q = j0 − 1 the g_e of element row j0 − 2 comes out meaningless, and unused:
                # that ring slot is overwritten at q = j0 + 1 before the first force reads it)
                twosrc = inband and lag > 0
                kq = kappa if inband else kap_off
                cq = chidt_k if inband else chidt
                # φ stays exactly 1 on an intact row (φ_c = 1 on rows q − 1 … q + 1) whose rate cannot be
                # negative there (``_intact_rates``)
                qfast = (imode < 2 and _stays_intact(rc0, q, ja, jb)
                         and (imode == 0 or _rows_exceed(sc, eo + (q - 1) % ne, eo + q % ne, nx - 1, ebound) == 0))
                if qfast:
                    _intact_phi_row(dst, rd, sc, _G2 + (q - 1) % 2, _G2 + q % 2, _IF2 + q % 2, _RF + q % 2,
                                    _GE2 + (q - 1) % 2, g1, fi1, ginv4, nx)
                else:
                    _phi_row(phi0, q, pb, rb, pc, rc, pa, ra, twosrc, sc, eo + (q - 1) % ne, eo + q % ne,
                             ss, _VX + q % nq, vyo + q % nq, dst, rd, _G2 + (q - 1) % 2, _G2 + q % 2,
                             _IF2 + q % 2, _RF + q % 2, _GE2 + (q - 1) % 2, left, right, kq, cq, e_c, g_delta,
                             ih2, idt, inv)
                if own:
                    fast[q] = 1 if qfast else 0
                    if qfast and lastfast:  # φ of rows q − 1, q unchanged: nothing released (as _booked_row)
                        red[q] = 0.0
                        rmin[q] = 1.0
                    else:
                        # φ_{c+1} of row q − 1: this block's (phi1), the halo row (ss[_PH]) or a held row (φ_c)
                        b1, r1 = (phi1, q - 1) if q - 1 >= j0 else ((ss, _PH) if q - 1 >= 1 else (phi0, 0))
                        red[q] = _booked_row(phi0, q, phi1, q, b1, r1, q == ny - 2, sc, hk)
                        rmin[q] = _row_min(phi1, q)
                lastfast = qfast
            else:
                lastfast = False
                _g_row(phi0, q, g_delta, sc, _G2 + q % 2, _IF2 + q % 2, 1.0)
                if q >= j0:
                    _ge_row(sc, _G2 + (q - 1) % 2, _G2 + q % 2, _GE2 + (q - 1) % 2, nx, inv)
            # 4. node row j = q − 1: η∇²v_c, then the first force, a_c, u_{c+1}, partial v_{c+1}
            j = q - 1
            if j >= j0:
                _damping_row(ss, _VX, vyo, (j - 1) % nq, j % nq, q % nq, etas, spans, sc, _LX, _LY)
                ql_, qu_ = _Q + 4 * ((j - 1) % nq), _Q + 4 * (j % nq)
                gl_, gu_, if_, rf_ = _GE2 + (j - 1) % 2, _GE2 + j % 2, _IF2 + j % 2, _RF + j % 2
                slot = _edge_slot(j, j0, j1, nedge, nblocks)
                # (two calls rather than one with the destination chosen at run time: in the first, LLVM
                # must see that u0 and u1 are one array, or its overlap check sends the loop to scalar code)
                if slot < 0:  # no other block reads row j: in place
                    _first_force(sc, ql_, qu_, gl_, gu_, if_, rf_, ss, _VX + j % nq, vyo + j % nq, ux0, uy0, ax, ay,
                                 ux0, uy0, vx0, vy0, j, j, left, right, dt, dt6, dt12)
                else:  # a neighbour block reads u_c, v_c of row j: deferred
                    db = dfr[b]
                    _first_force(sc, ql_, qu_, gl_, gu_, if_, rf_, ss, _VX + j % nq, vyo + j % nq, ux0, uy0, ax, ay,
                                 db[0], db[1], db[2], db[3], j, slot, left, right, dt, dt6, dt12)
    if nblocks > 1:  # (after every block: the rows the blocks deferred, into place)
        for b in prange(nblocks):
            j0 = 1 + (b * nint) // nblocks
            j1 = 1 + ((b + 1) * nint) // nblocks
            db = dfr[b]
            for j in range(j0, j1):
                slot = _edge_slot(j, j0, j1, nedge, nblocks)
                if slot >= 0:
                    _copy_row(db[0], slot, ux0, j)
                    _copy_row(db[1], slot, uy0, j)
                    _copy_row(db[2], slot, vx0, j)
                    _copy_row(db[3], slot, vy0, j)


@numba.njit(**_OPTS)
def _finish(phi, ux, uy, vx, vy, cst, nblocks, scratch):
    """Complete the partial v in place: v += 5Δt/12 ∇·(g_e(φ) P⁰(u))/f(φ) (as step 2 of ``_sweep``)."""
    dt, h, g_delta, j_min = cst[0], cst[1], cst[5], cst[6]
    left, right = int(cst[7]), int(cst[8])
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
        _g_row(phi, r, g_delta, sc, _G1 + r % 2, _IF1 + r % 2, c5)
        for r in range(j0, j1 + 1):
            m = r - 1
            _elem_row(ux, uy, phi, m, inv, j_min, g_delta, c5, sc, 0,
                      _Q + 4 * (m % 3), _G1 + m % 2, _G1 + r % 2, _IF1 + r % 2, _GE1 + m % 2, False, True)
            if r >= j0 + 1:
                j = r - 1
                _complete_v(vx, vy, j, sc, _Q + 4 * ((j - 1) % 3), _Q + 4 * (j % 3), _GE1 + (j - 1) % 2,
                            _GE1 + j % 2, _IF1 + j % 2, vx, j, vy, j, left, right)
