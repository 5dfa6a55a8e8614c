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

from .common import MIRROR
from .stencil import beeman_u, beeman_v, column_rule, corner_F, phi_euler, phi_rate, released_local

#: bound in the generated module (``dynfrac.kernels.cache.kernel_module``)
energy_fn = stress_fn = degr_fn = kin_fn = None

_OPTS = dict(parallel=True, nogil=True, error_model="numpy")
_HELP = dict(nogil=True, error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)

# --- per-block scratch rows (``scratch``, in the state's precision) ------------
# node rows of φ_c (ring of 2): g, 5Δt/(12 f)
_G1, _IF1 = 0, 2
# element rows: e (ring of 2); the stress combinations Q (4 rows, ring of 3, see
# ``_elem_row``); g_e(φ_c), g_e(φ_{c+1}) (rings of 2)
_E, _Q, _GE1, _GE2 = 4, 6, 18, 20
# node rows of φ_{c+1} (ring of 2): g, 1/f, (f(φ_{c+1}) − f(φ_c))/(Δt f(φ_{c+1}))
_G2, _IF2, _RF = 22, 24, 26
# node row: η∇²v_c (x, y); the local part of the energy the φ update of the row just updated released
# (``_phi_row``, summed with the gradient part by ``_booked_row``)
_LX, _LY, _GR = 28, 29, 30
_NR = 31
# --- per-block scratch rows (``scratch_s``, in the state's precision) ----------
# φ_{c+1} of a halo row; complete v_c (rings of 3)
_PH, _VX, _VY = 0, 1, 4
_NRS = 7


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
def _damping_row(vs, rl, rc, ru, etas, spans, sc, slx, sly):
    """η∇²v on the node row held in ring slot rc of vs (rl below, ru above) → sc[slx], sc[sly];
    ``etas`` is η/Δ² per column, evaluated on the column spans [a, b) of ``spans`` only
    (those with η ≠ 0; the rows hold zeros elsewhere)."""
    for s in range(spans.shape[0]):
        a, b = spans[s, 0], spans[s, 1]
        _damping_span(vs, _VX + rl, _VX + rc, _VX + ru, etas, a, b, sc, slx)
        _damping_span(vs, _VY + rl, _VY + rc, _VY + ru, etas, a, b, sc, sly)


@numba.njit(**_HELP)
def _damping_span(vs, rl, rc, ru, etas, a, b, sc, sl):
    """One component of ``_damping_row`` on columns [a, b) (one store stream: vectorises)."""
    for i in range(a, b):
        v = np.float64(vs[rc, i])
        sc[sl, i] = etas[i] * (np.float64(vs[rc, i + 1]) + np.float64(vs[rc, i - 1]) + np.float64(vs[ru, i])
                               + np.float64(vs[rl, i]) - 4.0 * v)


@numba.njit(**_HELP)
def _phi_row(phi0, r, sc, el, eu, vs, rv, dst, rd, sgl, sg2, sif2, srf, sge, left, right,
             kappa, chidt, e_c, g_delta, ih2, idt, inv, ja, jb, sub, sub_on, chidt_k):
    """φ_{c+1} on node row r → dst[rd] (stored precision), and g, 1/f, rate/f of it → sc rows;
    also g_e/(2Δ) of element row r−1 → sc[sge] (node row r−1's g in sc[sgl]) and the local part of the
    released energy, −Δg e − Δw e_c + ½|v|² f0 (f − f0)/f (``reference.booked_dissipation``) → sc[_GR].
    Rows of the sub-stepped band [ja, jb) take the band's last sub-step here (χΔt/k = ``chidt_k``) from
    ``sub``, which holds the k − 1 earlier ones (row r − ja + 1, see ``_phi_band``); with ``sub_on`` the
    rows outside it take one step without the κ∇²φ term (``reference.phi_band``)."""
    nx = phi0.shape[1]
    ginv = 0.25 * inv
    gprev = 0.0
    inband = r >= ja and r < jb
    if inband:  # the last sub-step: from the band's φ after k − 1 of them, with κ∇²φ
        src, rs, kap, cdt = sub, r - ja + 1, kappa, chidt_k
    else:
        src, rs, kap, cdt = phi0, r, 0.0 if sub_on else kappa, chidt
    for i in range(1, nx - 1):
        p0 = np.float64(phi0[r, i])
        g0, dg0, w0, dw0 = degr_fn(p0)
        f0, df0 = kin_fn(g0, dg0, g_delta)
        if inband:
            p = np.float64(src[rs, i])
            gs, dgs, ws, dws = degr_fn(p)
            fs, dfs = kin_fn(gs, dgs, g_delta)
        else:
            p, dgs, dws, dfs = p0, dg0, dw0, df0
        e_node = 0.25 * (sc[el, i - 1] + sc[el, i] + sc[eu, i - 1] + sc[eu, i])
        lap = (np.float64(src[rs, i + 1]) + np.float64(src[rs, i - 1]) + np.float64(src[rs + 1, i])
               + np.float64(src[rs - 1, i]) - 4.0 * p) * ih2
        vx = np.float64(vs[_VX + rv, i])
        vy = np.float64(vs[_VY + rv, i])
        v2 = vx * vx + vy * vy
        dst[rd, i] = phi_euler(p, cdt, phi_rate(kap, lap, dgs, e_node, dws, e_c, dfs, v2))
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


@numba.njit(**_HELP)
def _first_force(sc, ql, qu, gl, gu, sif2, srf, vs, rv, ux0, uy0, ax, ay, ux1, uy1, vx1, vy1, j, left, right,
                 dt, dt6, dt12):
    """Node row j: a_c (first force) → a, u_{c+1} → u1, the partial Beeman sum of v_{c+1} → v1."""
    nx = ux0.shape[1]
    for i in range(1, nx - 1):
        fi = sc[sif2, i]
        rf = sc[srf, i]
        vx = np.float64(vs[_VX + rv, i])
        vy = np.float64(vs[_VY + rv, i])
        # ã − ∇·(g_e P⁰(u_{c+1}))/f: the part of step c's second acceleration known now
        tx = sc[_LX, i] - rf * vx
        ty = sc[_LY, i] - rf * vy
        anx = _div(sc, ql, qu, gl, gu, i) * fi + tx
        any_ = _div(sc, ql + 2, qu + 2, gl, gu, i) * fi + ty
        apx = np.float64(ax[j, i])
        apy = np.float64(ay[j, i])
        ux1[j, i] = beeman_u(np.float64(ux0[j, i]), vx, anx, apx, dt, dt6)
        uy1[j, i] = beeman_u(np.float64(uy0[j, i]), vy, any_, apy, dt, dt6)
        vx1[j, i] = beeman_v(vx, tx, anx, apx, dt12)  # ã's ∇·P(u_{c+1}) part: next sweep's _complete_v
        vy1[j, i] = beeman_v(vy, ty, any_, apy, dt12)
        ax[j, i] = anx
        ay[j, i] = any_
    cx, cy = _VX + rv, _VY + rv
    for c, n, m in ((0, 1, left == MIRROR), (nx - 1, nx - 2, right == MIRROR)):  # column c, its neighbour n
        ux1[j, c] = column_rule(m, ux1[j, n], ux0[j, c])
        uy1[j, c] = column_rule(m, uy1[j, n], uy0[j, c])
        vx1[j, c] = column_rule(m, vx1[j, n], vs[cx, c])
        vy1[j, c] = column_rule(m, vy1[j, n], vs[cy, c])
        ax[j, c] = column_rule(m, ax[j, n], ax[j, c])
        ay[j, c] = column_rule(m, ay[j, n], ay[j, c])


@numba.njit(**_HELP)
def _copy_row(src, r, dst, rd):
    for i in range(src.shape[1]):
        dst[rd, i] = src[r, i]


# --- sweeps -------------------------------------------------------------------

@numba.njit(**_OPTS)
def _sweep(phi0, ux0, uy0, vx0, vy0, ax, ay,
           phi1, ux1, uy1, vx1, vy1,
           etas, spans, cst, second, nblocks, scratch, scratch_s, red, ja, jb, sub, rmin, sub_on, bq, k_sub):
    """One sweep: (φ_c, u_c, v_c partial if ``second`` else complete, a_{c−1})
    → (φ_{c+1}, u_{c+1}, v_{c+1} partial, a_c in place); red[r] = the energy row r's φ update released
    (``_booked_row``, Δ² aside); rmin[r] = min_row φ_{c+1}. Node rows [ja, jb) take the last of their
    ``k_sub`` φ sub-steps from ``sub`` (the first k − 1 taken by ``_phi_band``), and their element rows
    [ja − 1, jb) are loaded from ``bq`` (which ``_phi_band`` filled) instead of evaluated again.
    ``cst``: the step's scalars (``StepConstants.array``)."""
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
    ea = ja - 1 if sub_on else ny  # element rows [ea, jb) come from bq
    for b in prange(nblocks):
        if b == 0:
            for src, dst in ((phi0, phi1), (ux0, ux1), (uy0, uy1), (vx0, vx1), (vy0, vy1)):
                _copy_row(src, 0, dst, 0)
                _copy_row(src, ny - 1, dst, ny - 1)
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
        for i in range(nx):
            sc[_LX, i] = 0.0
            sc[_LY, i] = 0.0
        # prologue: g(φ_c) on node rows j0−2, j0−1; element row j0−2. (g(φ_c) and g_e(φ_c) are only
        # used by the second force, i.e. when ``second``; computing them always keeps one code path.)
        if j0 - 2 >= 0:
            m = j0 - 2
            _g_row(phi0, m, g_delta, sc, _G1 + m % 2, _IF1 + m % 2, c5)
            if m >= ea and m < jb:
                _load_elem_row(bq, m - ea, phi0, m, inv, g_delta, c5, sc, _E + m % 2, _Q + 4 * (m % 3),
                               _G1 + m % 2, _G1 + (m + 1) % 2, _IF1 + (m + 1) % 2, _GE1 + m % 2)
            else:
                _elem_row(ux0, uy0, phi0, m, inv, j_min, g_delta, c5, sc,
                          _E + m % 2, _Q + 4 * (m % 3), _G1 + m % 2, _G1 + (m + 1) % 2, _IF1 + (m + 1) % 2,
                          _GE1 + m % 2, True, True)
        else:
            _g_row(phi0, 0, g_delta, sc, _G1, _IF1, c5)
        for k in range(j0 - 1, j1 + 1):
            # 1. e, P⁰ of element row k, g(φ_c) on node row k+1, g_e(φ_c) of element row k
            if k >= ea and k < jb:
                _load_elem_row(bq, k - ea, phi0, k, inv, g_delta, c5, sc, _E + k % 2, _Q + 4 * (k % 3),
                               _G1 + k % 2, _G1 + (k + 1) % 2, _IF1 + (k + 1) % 2, _GE1 + k % 2)
            elif k <= ny - 2:
                _elem_row(ux0, uy0, phi0, k, inv, j_min, g_delta, c5,
                          sc, _E + k % 2, _Q + 4 * (k % 3), _G1 + k % 2, _G1 + (k + 1) % 2, _IF1 + (k + 1) % 2,
                          _GE1 + k % 2, True, True)
            # 2. complete v_c on node row k, then η∇²v_c on row k−1
            rv = k % 3
            if second and k >= 1 and k <= ny - 2:
                _complete_v(vx0, vy0, k, sc, _Q + 4 * ((k - 1) % 3), _Q + 4 * (k % 3), _GE1 + (k - 1) % 2,
                            _GE1 + k % 2, _IF1 + k % 2, ss, _VX + rv, ss, _VY + rv, left, right)
            else:
                _copy_row(vx0, k, ss, _VX + rv)
                _copy_row(vy0, k, ss, _VY + rv)
            if k >= j0 + 1:
                _damping_row(ss, (k - 2) % 3, (k - 1) % 3, rv, etas, spans, sc, _LX, _LY)
            # 3. φ_{c+1} on node row k, with g, 1/f and rate/f of it; 4. g_e(φ_{c+1}) of element row k−1
            q = k % 2
            ql = (k - 1) % 2
            if k >= 1 and k <= ny - 2:
                own = k >= j0 and k < j1
                dst, rd = (phi1, k) if own else (ss, _PH)
                # (at k = j0 − 1 the g_e of element row j0 − 2 comes out meaningless, and unused:
                # that ring slot is overwritten at k = j0 + 1 before the first force reads it)
                _phi_row(phi0, k, sc, _E + ql, _E + q, ss, rv, dst, rd, _G2 + ql, _G2 + q,
                         _IF2 + q, _RF + q, _GE2 + ql, left, right, kappa, chidt, e_c, g_delta, ih2, idt, inv,
                         ja, jb, sub, sub_on, chidt_k)
                if own:
                    # φ_{c+1} of row k − 1: this block's (phi1), the halo row (ss[_PH]) or a held row (φ_c)
                    b1, rb = (phi1, k - 1) if k - 1 >= j0 else ((ss, _PH) if k - 1 >= 1 else (phi0, 0))
                    red[k] = _booked_row(phi0, k, phi1, k, b1, rb, k == ny - 2, sc, hk)
                    rmin[k] = _row_min(phi1, k)
            else:
                _g_row(phi0, k, g_delta, sc, _G2 + q, _IF2 + q, 1.0)
                if k >= j0:
                    _ge_row(sc, _G2 + ql, _G2 + q, _GE2 + ql, nx, inv)
            # 5. node row k−1: first force, a_c, u_{c+1}, partial v_{c+1}
            if k >= j0 + 1:
                j = k - 1
                _first_force(sc, _Q + 4 * ((j - 1) % 3), _Q + 4 * (j % 3), _GE2 + (j - 1) % 2, _GE2 + j % 2,
                             _IF2 + j % 2, _RF + j % 2, ss, j % 3, ux0, uy0, ax, ay, ux1, uy1, vx1, vy1, j,
                             left, right, dt, dt6, dt12)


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


@numba.njit(**_HELP)
def _store_elem_row(sc, se, sq, bq, lm):
    """Element row quantities e (sc[se]) and Q (sc[sq:sq+4]) → band store bq[0:5, lm] (``_phi_band``)."""
    for i in range(bq.shape[2] - 1):
        bq[0, lm, i] = sc[se, i]
        bq[1, lm, i] = sc[sq, i]
        bq[2, lm, i] = sc[sq + 1, i]
        bq[3, lm, i] = sc[sq + 2, i]
        bq[4, lm, i] = sc[sq + 3, i]


@numba.njit(**_HELP)
def _load_elem_row(bq, lm, phi, m, inv, g_delta, c5, out, se, sq, sga, sgb, sif, sge):
    """``_elem_row`` (energy and degradation on) for an element row that ``_phi_band`` evaluated and
    stored in bq[:, lm]: e and Q copied from there (bitwise what ``_elem_row`` would compute), the
    degradation part of node row m + 1 computed as there."""
    ne = phi.shape[1] - 1
    ginv = 0.25 * inv
    r = m + 1
    g, dg, w, dw = degr_fn(np.float64(phi[r, 0]))
    f, df = kin_fn(g, dg, g_delta)
    out[sgb, 0] = g
    out[sif, 0] = c5 / f
    gprev = g
    for i in range(ne):
        out[se, i] = bq[0, lm, i]
        out[sq, i] = bq[1, lm, i]
        out[sq + 1, i] = bq[2, lm, i]
        out[sq + 2, i] = bq[3, lm, i]
        out[sq + 3, i] = bq[4, lm, i]
        g, dg, w, dw = degr_fn(np.float64(phi[r, i + 1]))
        f, df = kin_fn(g, dg, g_delta)
        out[sgb, i + 1] = g
        out[sif, i + 1] = c5 / f
        out[sge, i] = ginv * (out[sga, i] + out[sga, i + 1] + gprev + g)
        gprev = g


@numba.njit(**_OPTS)
def _phi_band(phi, ux, uy, vx, vy, ja, jb, cst, second, nblocks, scratch, be, bvx, bvy, bq, wa, wb, nsub):
    """The first ``nsub`` (= k − 1) of the k forward-Euler φ sub-steps of the band [ja, jb), u_c and v_c
    frozen (the k-th is taken by ``_sweep``'s ``_phi_row``). Their frozen inputs first: e at the nodes
    (mean of the four elements' e(F(u_c))) → be, v_c complete (the partial Beeman sum finished as in
    ``_finish`` when ``second``) → bvx, bvy (band row r is row r − ja of these), and each element row
    m ∈ [ja − 1, jb) evaluated on the way (e, Q) → bq[:, m − ja + 1], which ``_sweep`` loads instead of
    evaluating it again. wa, wb: the sub-steps' ping-pong arrays, node rows ja − 1 … jb (the first and
    last held at φ_c); returns the one that holds the result (wa when ``nsub`` = 0). (The energy released
    is booked once per step, from φ_c and φ_{c+1}, by ``_booked_row``: the sub-steps' changes telescope.)"""
    dt, h, kappa, chi, e_c, g_delta, j_min = cst[0], cst[1], cst[2], cst[3], cst[4], cst[5], cst[6]
    left, right = int(cst[7]), int(cst[8])
    nx = phi.shape[1]
    n = jb - ja
    inv = 0.5 / h
    ih2 = 1.0 / (h * h)
    c5 = 5.0 * dt / 12.0
    chidt = chi * dt / (nsub + 1)
    for b in prange(nblocks):
        r0 = ja + (b * n) // nblocks
        r1 = ja + ((b + 1) * n) // nblocks
        if r0 >= r1:
            continue
        sc = scratch[b]
        m = r0 - 1
        _g_row(phi, m, g_delta, sc, _G1 + m % 2, _IF1 + m % 2, c5)
        _elem_row(ux, uy, phi, m, inv, j_min, g_delta, c5, sc, _E + m % 2,
                  _Q + 4 * (m % 3), _G1 + m % 2, _G1 + (m + 1) % 2, _IF1 + (m + 1) % 2, _GE1 + m % 2, True, True)
        if b == 0:
            _store_elem_row(sc, _E + m % 2, _Q + 4 * (m % 3), bq, 0)
        # φ_c of node rows ja − 1 … jb → wa (each row by one block)
        for r in range(r0 - 1 if b == 0 else r0, r1 + 1 if r1 == jb else r1):
            _copy_row(phi, r, wa, r - ja + 1)
        for r in range(r0, r1):
            _elem_row(ux, uy, phi, r, inv, j_min, g_delta, c5, sc, _E + r % 2,
                      _Q + 4 * (r % 3), _G1 + r % 2, _G1 + (r + 1) % 2, _IF1 + (r + 1) % 2, _GE1 + r % 2, True, True)
            _store_elem_row(sc, _E + r % 2, _Q + 4 * (r % 3), bq, r - ja + 1)
            el, eu = _E + (r - 1) % 2, _E + r % 2
            lr = r - ja
            for i in range(1, nx - 1):
                be[lr, i] = 0.25 * (sc[el, i - 1] + sc[el, i] + sc[eu, i - 1] + sc[eu, i])
            if second:
                _complete_v(vx, vy, r, sc, _Q + 4 * ((r - 1) % 3), _Q + 4 * (r % 3), _GE1 + (r - 1) % 2,
                            _GE1 + r % 2, _IF1 + r % 2, bvx, lr, bvy, lr, left, right)
            else:
                _copy_row(vx, r, bvx, lr)
                _copy_row(vy, r, bvy, lr)
    _copy_row(wa, 0, wb, 0)
    _copy_row(wa, n + 1, wb, n + 1)
    src, dst = wa, wb
    for _ in range(nsub):
        for lr in prange(1, n + 1):
            for i in range(1, nx - 1):
                p = np.float64(src[lr, i])
                g0, dg0, w0, dw0 = degr_fn(p)
                f0, df0 = kin_fn(g0, dg0, g_delta)
                lap = (np.float64(src[lr, i + 1]) + np.float64(src[lr, i - 1]) + np.float64(src[lr + 1, i])
                       + np.float64(src[lr - 1, i]) - 4.0 * p) * ih2
                wx = np.float64(bvx[lr - 1, i])
                wy = np.float64(bvy[lr - 1, i])
                dst[lr, i] = phi_euler(p, chidt, phi_rate(kappa, lap, dg0, be[lr - 1, i], dw0, e_c, df0,
                                                          wx * wx + wy * wy))
            dst[lr, 0] = column_rule(left == MIRROR, dst[lr, 1], src[lr, 0])
            dst[lr, nx - 1] = column_rule(right == MIRROR, dst[lr, nx - 2], src[lr, nx - 1])
        src, dst = dst, src
    return src
