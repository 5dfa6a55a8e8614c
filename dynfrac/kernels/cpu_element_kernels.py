"""CPU kernels of the element-consistent mass (``model.mass = "element"``; ``dynfrac.kernels.cpu_element``).

A kernel template, like ``cpu_kernels.py``: ``energy_fn``, ``stress_fn``, ``degr_fn``, ``kin_fn`` are module
globals that ``dynfrac.kernels.cache`` binds per physics combination in a generated copy compiled with
``cache=True``. Each kernel is one parallel pass (``prange`` over rows) that mirrors one stage of
``ReferenceStepper._one`` with the element mass, with the same point operators (``dynfrac.kernels.stencil``)
and the sums taken in the reference's order, so the two agree to round-off. Arrays: (ny, nx) node arrays,
(ny − 1, nx − 1) element arrays; work arrays float64, state arrays any float dtype (read in float64, written
in their own precision: the reference's rounding points).
"""
from __future__ import annotations

import numba
import numpy as np
from numba import prange

from .stencil import beeman_u, beeman_v, column_rule, corner_F, phi_euler, phi_rate, released_local

#: bound in the generated module (``dynfrac.kernels.cache.kernel_module``)
energy_fn = stress_fn = degr_fn = kin_fn = None

_OPTS = dict(parallel=True, nogil=True, error_model="numpy")


@numba.njit(**_OPTS)
def elements(ux, uy, inv, j_min, with_energy, E, Pxx, Pxy, Pyx, Pyy):
    """Element centres: P⁰ = ∂e/∂F(F) → Pxx … Pyy and (``with_energy``) e(F) → E, F by ``corner_F``."""
    ne_y, ne_x = Pxx.shape
    for m in prange(ne_y):
        for i in range(ne_x):
            Fxx, Fxy, Fyx, Fyy = corner_F(
                np.float64(ux[m, i]), np.float64(ux[m, i + 1]), np.float64(ux[m + 1, i]), np.float64(ux[m + 1, i + 1]),
                np.float64(uy[m, i]), np.float64(uy[m, i + 1]), np.float64(uy[m + 1, i]), np.float64(uy[m + 1, i + 1]),
                inv)
            if with_energy:
                E[m, i] = energy_fn(Fxx, Fxy, Fyx, Fyy, j_min)
            a, b, c, d = stress_fn(Fxx, Fxy, Fyx, Fyy, j_min)
            Pxx[m, i], Pxy[m, i], Pyx[m, i], Pyy[m, i] = a, b, c, d


@numba.njit(**_OPTS)
def degradation(phi, G):
    """G = g(φ) at every node."""
    ny, nx = phi.shape
    for j in prange(ny):
        for i in range(nx):
            G[j, i] = degr_fn(np.float64(phi[j, i]))[0]


@numba.njit(inline="always")
def _ge(G, m, i):
    """g_e of element (m, i): the corner mean of g, in ``operators.corner_mean``'s order."""
    return 0.25 * (G[m, i] + G[m, i + 1] + G[m + 1, i] + G[m + 1, i + 1])


@numba.njit(inline="always")
def _node_mean(A, j, i):
    """The mean of element array A over the four elements of interior node (j, i), ``operators.node_mean``'s
    order."""
    return 0.25 * (A[j - 1, i - 1] + A[j - 1, i] + A[j, i - 1] + A[j, i])


@numba.njit(**_OPTS)
def node_mass(G, g_delta, F):
    """F = f_n at the interior nodes: kin(ḡ_n), ḡ_n = the node mean of the elements' g_e (``operators.mass_factor``)."""
    ny, nx = G.shape
    for j in prange(1, ny - 1):
        for i in range(1, nx - 1):
            gbar = 0.25 * ((_ge(G, j - 1, i - 1) + _ge(G, j - 1, i)) + _ge(G, j, i - 1) + _ge(G, j, i))
            F[j, i] = kin_fn(gbar, 0.0, g_delta)[0]


@numba.njit(**_OPTS)
def drive(vx, vy, E, EN, V2D):
    """Interior nodes: EN = the node mean of the element energies E (e at the node, Eq. A.8); V2D = the
    element mass's |v|² of the φ drive, the node mean of the corner mean of |v|² with boundary nodes as 0
    (``ReferenceStepper.phi_drive_v2``)."""
    ny, nx = vx.shape
    for j in prange(1, ny - 1):
        for i in range(1, nx - 1):
            EN[j, i] = 0.25 * (E[j - 1, i - 1] + E[j - 1, i] + E[j, i - 1] + E[j, i])
            acc = 0.0
            for m in range(j - 1, j + 1):
                for n in range(i - 1, i + 1):
                    c = 0.0
                    for q in range(m, m + 2):
                        for p in range(n, n + 2):
                            if 0 < q < ny - 1 and 0 < p < nx - 1:
                                a, b = np.float64(vx[q, p]), np.float64(vy[q, p])
                                c += a * a + b * b
                    acc += 0.25 * c
            V2D[j, i] = 0.25 * acc


@numba.njit(**_OPTS)
def phi_euler_rows(src, dst, r0, r1, kap_rows, chidt, EN, V2D, e_c, g_delta, ih2, mirror_l, mirror_r):
    """One forward-Euler φ step with irreversibility and φ ≥ 0 on node rows [r0, r1) (interior columns; the
    left/right columns by their rule), from φ of rows r0 − 1 … r1 in ``src`` → ``dst`` (its precision);
    κ of row r is kap_rows[r]."""
    nx = src.shape[1]
    for j in prange(r0, r1):
        kap = kap_rows[j]
        for i in range(1, nx - 1):
            p = np.float64(src[j, i])
            g, dg, w, dw = degr_fn(p)
            f, df = kin_fn(g, dg, g_delta)
            lap = (np.float64(src[j, i + 1]) + np.float64(src[j, i - 1]) + np.float64(src[j + 1, i])
                   + np.float64(src[j - 1, i]) - 4.0 * p) * ih2
            dst[j, i] = phi_euler(p, chidt, phi_rate(kap, lap, dg, EN[j, i], dw, e_c, df, V2D[j, i]))
        _edge_columns(dst, src, j, mirror_l, mirror_r)


@numba.njit(**_OPTS)
def copy_rows(src, dst, r0, r1):
    """dst[r0:r1] = src[r0:r1]."""
    nx = src.shape[1]
    for j in prange(r0, r1):
        for i in range(nx):
            dst[j, i] = src[j, i]


@numba.njit(**_OPTS)
def booking(phi0, phi1, vx, vy, G0, G1, F0, F1, EN, e_c, red):
    """red[j] = node row j's part of ``ReferenceStepper.booked_dissipation`` (Δ² and ½κ aside: the local sum of
    the interior nodes, and the change of Σ(Δφ)² over the horizontal edges of interior row j and the vertical
    edges of the interior columns between rows j and j + 1), as (local, grad) in red[j, 0], red[j, 1]."""
    ny, nx = phi0.shape
    for j in prange(ny):
        s = 0.0
        e = 0.0
        if 0 < j < ny - 1:
            for i in range(1, nx - 1):
                w0 = degr_fn(np.float64(phi0[j, i]))[2]
                w1 = degr_fn(np.float64(phi1[j, i]))[2]
                a, b = np.float64(vx[j, i]), np.float64(vy[j, i])
                f1 = F1[j, i]
                s += released_local(G0[j, i], G1[j, i], w0, w1, F0[j, i], 1.0 / f1, f1, EN[j, i], e_c, a * a + b * b)
            for i in range(nx - 1):
                d1 = np.float64(phi1[j, i + 1]) - np.float64(phi1[j, i])
                d0 = np.float64(phi0[j, i + 1]) - np.float64(phi0[j, i])
                e += d1 * d1 - d0 * d0
        if j < ny - 1:
            for i in range(1, nx - 1):
                d1 = np.float64(phi1[j + 1, i]) - np.float64(phi1[j, i])
                d0 = np.float64(phi0[j + 1, i]) - np.float64(phi0[j, i])
                e += d1 * d1 - d0 * d0
        red[j, 0] = s
        red[j, 1] = e


@numba.njit(inline="always")
def _div(G, Px, Py, j, i, inv):
    """One component of ∇·(g_e P) at interior node (j, i) (``operators.divergence`` of g_e·P)."""
    ur, ul, lr, ll = _ge(G, j, i), _ge(G, j, i - 1), _ge(G, j - 1, i), _ge(G, j - 1, i - 1)
    dx = ur * Px[j, i] - ul * Px[j, i - 1] + lr * Px[j - 1, i] - ll * Px[j - 1, i - 1]
    dy = ur * Py[j, i] - lr * Py[j - 1, i] + ul * Py[j, i - 1] - ll * Py[j - 1, i - 1]
    return (dx + dy) * inv


@numba.njit(inline="always")
def _damp(v, eta_i, j, i, ih2):
    """η ∇²v at interior node (j, i) (``operators.laplacian``'s order)."""
    return eta_i * ((np.float64(v[j, i + 1]) + np.float64(v[j, i - 1]) + np.float64(v[j + 1, i])
                     + np.float64(v[j - 1, i]) - 4.0 * np.float64(v[j, i])) * ih2)


@numba.njit(inline="always")
def _edge_columns(new, old, j, mirror_l, mirror_r):
    """Node row j's left/right columns of ``new`` by their rule (``stencil.column_rule``; ``old``: the held values)."""
    k = new.shape[1] - 1
    new[j, 0] = column_rule(mirror_l, new[j, 1], old[j, 0])
    new[j, k] = column_rule(mirror_r, new[j, k - 1], old[j, k])


@numba.njit(**_OPTS)
def first_force(ux, uy, vx, vy, apx, apy, G1, F0, F1, Pxx, Pxy, Pyx, Pyy, eta, inv, ih2, dt, mirror_l, mirror_r,
                ux1, uy1, ANX, ANY):
    """a_n = (∇·(g_e P⁰(u_n)) − (f1 − f0)/Δt v_n)/f1 + η∇²v_n → ANX, ANY (interior, float64), and
    u_{n+1} (Beeman; held rows, left/right columns by their rule) → ux1, uy1 (their precision)."""
    ny, nx = ux.shape
    dt6 = dt * dt / 6.0
    idt = 1.0 / dt
    for j in prange(ny):
        if j == 0 or j == ny - 1:
            for i in range(nx):
                ux1[j, i] = ux[j, i]
                uy1[j, i] = uy[j, i]
            continue
        for i in range(1, nx - 1):
            f1 = F1[j, i]
            rate = (f1 - F0[j, i]) * idt
            vxi, vyi = np.float64(vx[j, i]), np.float64(vy[j, i])
            anx = (_div(G1, Pxx, Pxy, j, i, inv) - rate * vxi) / f1 + _damp(vx, eta[i], j, i, ih2)
            any_ = (_div(G1, Pyx, Pyy, j, i, inv) - rate * vyi) / f1 + _damp(vy, eta[i], j, i, ih2)
            ANX[j, i] = anx
            ANY[j, i] = any_
            ux1[j, i] = beeman_u(np.float64(ux[j, i]), vxi, anx, np.float64(apx[j, i]), dt, dt6)
            uy1[j, i] = beeman_u(np.float64(uy[j, i]), vyi, any_, np.float64(apy[j, i]), dt, dt6)
        _edge_columns(ux1, ux, j, mirror_l, mirror_r)
        _edge_columns(uy1, uy, j, mirror_l, mirror_r)


@numba.njit(**_OPTS)
def second_force(vx, vy, apx, apy, G1, F0, F1, Pxx, Pxy, Pyx, Pyy, eta, inv, ih2, dt, mirror_l, mirror_r,
                 ANX, ANY, vx1, vy1):
    """ã = (∇·(g_e P⁰(u_{n+1})) − (f1 − f0)/Δt v_n)/f1 + η∇²v_n, v_{n+1} (Beeman) → vx1, vy1 (their precision;
    held rows, columns by their rule), then a_{n−1} ← a_n in place (apx, apy; columns by their rule)."""
    ny, nx = vx.shape
    dt12 = dt / 12.0
    idt = 1.0 / dt
    for j in prange(ny):
        if j == 0 or j == ny - 1:
            for i in range(nx):
                vx1[j, i] = vx[j, i]
                vy1[j, i] = vy[j, i]
            continue
        for i in range(1, nx - 1):
            f1 = F1[j, i]
            rate = (f1 - F0[j, i]) * idt
            vxi, vyi = np.float64(vx[j, i]), np.float64(vy[j, i])
            atx = (_div(G1, Pxx, Pxy, j, i, inv) - rate * vxi) / f1 + _damp(vx, eta[i], j, i, ih2)
            aty = (_div(G1, Pyx, Pyy, j, i, inv) - rate * vyi) / f1 + _damp(vy, eta[i], j, i, ih2)
            vx1[j, i] = beeman_v(vxi, atx, ANX[j, i], np.float64(apx[j, i]), dt12)
            vy1[j, i] = beeman_v(vyi, aty, ANY[j, i], np.float64(apy[j, i]), dt12)
        _edge_columns(vx1, vx, j, mirror_l, mirror_r)
        _edge_columns(vy1, vy, j, mirror_l, mirror_r)
        for i in range(1, nx - 1):
            apx[j, i] = ANX[j, i]
            apy[j, i] = ANY[j, i]
        _edge_columns(apx, apx, j, mirror_l, mirror_r)  # (fixed columns keep a_{n−1})
        _edge_columns(apy, apy, j, mirror_l, mirror_r)
