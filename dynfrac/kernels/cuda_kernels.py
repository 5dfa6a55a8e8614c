"""CUDA kernels of the ``cuda`` backend (see ``dynfrac.kernels.cuda`` for the scheme's layout on the device).

This module is a template, like ``cpu_kernels``: the pointwise physics (``energy_fn``, ``stress_fn``,
``degr_fn``, ``kin_fn``) and the launch constants (``BX``, ``BY``: threads per block; ``STORE``: the state's
storage dtype) are module globals that ``dynfrac.kernels.cache`` binds in a generated copy of this file, one
per physics combination, block shape and dtype; that copy is compiled with ``cache=True``, so numba-cuda
keeps the kernels on disk and a later process loads them instead of compiling (kernels built in a closure,
as before, cannot be cached). Do not call these kernels from this module itself.
"""
from __future__ import annotations

import numba
from numba import cuda  # module global: the simulator swaps it inside kernels

from .common import PHI_BAND_TOL
from .stencil import beeman_u, beeman_v, corner_F, phi_euler, phi_rate, released_local

BIND_AS_IS = True  # the model functions themselves (numba-cuda compiles them for the device)
#: bound in the generated module (``dynfrac.kernels.cache.kernel_module``)
energy_fn = stress_fn = degr_fn = kin_fn = None
BX, BY, STORE = 32, 8, "float64"  # bound in the generated module

_KOPTS = dict(fastmath=False)
NT = BX * BY
f64 = numba.float64
store = numba.float32 if STORE == "float32" else numba.float64
# shared-memory regions, relative to the tile origin (j0, i0); inclusive ranges
H4, W4 = BY + 4, BX + 4  # nodes    [-2, B+1]: u_n, φ_n
HE, WE = BY + 3, BX + 3  # elements [-2, B]:   e(F(u_n))
H2, W2 = BY + 2, BX + 2  # nodes    [-1, B]:   v_n, φ_{n+1}, g(φ_{n+1})
HS, WS = BY + 1, BX + 1  # elements [-1, B-1]: g_e ∂e/∂F


@cuda.jit(device=True, inline=True)
def tile_F(X, Y, r, c, inv):
    """F at the element whose lower-left corner is (r, c) of the staged tiles X = u_x, Y = u_y."""
    return corner_F(X[r, c], X[r, c + 1], X[r + 1, c], X[r + 1, c + 1],
                    Y[r, c], Y[r, c + 1], Y[r + 1, c], Y[r + 1, c + 1], inv)

@cuda.jit(**_KOPTS)
def pass1(s0, s1, acc, eta, cst, part, band, sub):
    """Pass 1 of one step: reads s0 (φ, u, v at n) and acc (a_{n−1}); writes s1 and acc (a_n).
    Node rows band[0] ≤ j < band[1] take φ_{n+1} from ``sub`` (the φ sub-steps, ``substep``)."""
    tx = cuda.threadIdx.x
    ty = cuda.threadIdx.y
    tid = ty * BX + tx
    ny = s0.shape[1]
    nx = s0.shape[2]
    i0 = 1 + cuda.blockIdx.x * BX
    j0 = 1 + cuda.blockIdx.y * BY
    dt = cst[0]
    h = cst[1]
    kappa = cst[2]
    chi = cst[3]
    e_c = cst[4]
    g_delta = cst[5]
    j_min = cst[6]
    left_m = cst[7] > 0.5
    right_m = cst[8] > 0.5
    inv = 0.5 / h
    h2 = h * h
    chidt = chi * dt
    hk = 0.5 * kappa / h2
    dt6 = dt * dt / 6.0
    dt12 = dt / 12.0

    sP0 = cuda.shared.array((H4, W4), f64)
    sUx = cuda.shared.array((H4, W4), f64)
    sUy = cuda.shared.array((H4, W4), f64)
    sVx = cuda.shared.array((H2, W2), f64)
    sVy = cuda.shared.array((H2, W2), f64)
    sE = cuda.shared.array((HE, WE), f64)
    sP1 = cuda.shared.array((H2, W2), f64)
    sG1 = cuda.shared.array((H2, W2), f64)
    sS = cuda.shared.array((4, HS, WS), f64)
    sRed = cuda.shared.array(NT, f64)
    ja = band[0]
    jb = band[1]
    sub_on = band[2] > 0

    # 1. u_n, φ_n on nodes [-2, B+1]; v_n on nodes [-1, B] (outside the grid: φ = 1, u = v = 0)
    for k in range(tid, H4 * W4, NT):
        r = k // W4
        c = k - r * W4
        j = j0 - 2 + r
        i = i0 - 2 + c
        if j >= 0 and j < ny and i >= 0 and i < nx:
            sP0[r, c] = s0[0, j, i]
            sUx[r, c] = s0[1, j, i]
            sUy[r, c] = s0[2, j, i]
        else:
            sP0[r, c] = 1.0
            sUx[r, c] = 0.0
            sUy[r, c] = 0.0
    for k in range(tid, H2 * W2, NT):
        r = k // W2
        c = k - r * W2
        j = j0 - 1 + r
        i = i0 - 1 + c
        if j >= 0 and j < ny and i >= 0 and i < nx:
            sVx[r, c] = s0[3, j, i]
            sVy[r, c] = s0[4, j, i]
        else:
            sVx[r, c] = 0.0
            sVy[r, c] = 0.0
    cuda.syncthreads()

    # 2. e(F(u_n)) on elements [-2, B]; element (r, c) has corner nodes (r..r+1, c..c+1) of region 1
    for k in range(tid, HE * WE, NT):
        r = k // WE
        c = k - r * WE
        Fxx, Fxy, Fyx, Fyy = tile_F(sUx, sUy, r, c, inv)
        sE[r, c] = energy_fn(Fxx, Fxy, Fyx, Fyy, j_min)
    cuda.syncthreads()

    # 3. φ_{n+1} (rounded to storage) on nodes [-1, B]; node (r, c) is (r+1, c+1) of region 1
    for k in range(tid, H2 * W2, NT):
        r = k // W2
        c = k - r * W2
        j = j0 - 1 + r
        i = i0 - 1 + c
        p = sP0[r + 1, c + 1]
        if j >= 1 and j <= ny - 2 and i >= 1 and i <= nx - 2:
            g, dg, w, dw = degr_fn(p)
            f, df = kin_fn(g, dg, g_delta)
            e_node = 0.25 * (sE[r, c] + sE[r, c + 1] + sE[r + 1, c] + sE[r + 1, c + 1])
            lap = (sP0[r + 1, c + 2] + sP0[r + 1, c] + sP0[r + 2, c + 1] + sP0[r, c + 1] - 4.0 * p) / h2
            if sub_on and (j < ja or j >= jb):  # outside the band: no κ∇²φ (reference.phi_band)
                lap = 0.0
            vx = sVx[r, c]
            vy = sVy[r, c]
            pn = phi_euler(p, chidt, phi_rate(kappa, lap, dg, e_node, dw, e_c, df, vx * vx + vy * vy))
            if j >= ja and j < jb:
                sP1[r, c] = f64(sub[j, i])
            else:
                sP1[r, c] = f64(store(pn))
        else:  # held rows/columns keep φ_n; mirrored columns are fixed up in stage 4
            sP1[r, c] = p
    cuda.syncthreads()

    # 4. g(φ_{n+1}) on nodes [-1, B], mirrored columns taking their interior neighbour's φ_{n+1}
    for k in range(tid, H2 * W2, NT):
        r = k // W2
        c = k - r * W2
        j = j0 - 1 + r
        i = i0 - 1 + c
        p = sP1[r, c]
        if j >= 1 and j <= ny - 2:
            if i == 0 and left_m:
                p = sP1[r, c + 1]
            elif i == nx - 1 and right_m:
                p = sP1[r, c - 1]
        g, dg, w, dw = degr_fn(p)
        sG1[r, c] = g
    cuda.syncthreads()

    # 5. g_e ∂e/∂F(u_n) on elements [-1, B-1]; corners: region-1 nodes (r+1.., c+1..), region-3 (r.., c..)
    for k in range(tid, HS * WS, NT):
        r = k // WS
        c = k - r * WS
        Fxx, Fxy, Fyx, Fyy = tile_F(sUx, sUy, r + 1, c + 1, inv)
        ge = 0.25 * (sG1[r, c] + sG1[r, c + 1] + sG1[r + 1, c] + sG1[r + 1, c + 1])
        Pxx, Pxy, Pyx, Pyy = stress_fn(Fxx, Fxy, Fyx, Fyy, j_min)
        sS[0, r, c] = ge * Pxx
        sS[1, r, c] = ge * Pxy
        sS[2, r, c] = ge * Pyx
        sS[3, r, c] = ge * Pyy
    cuda.syncthreads()

    # 6. own node: first force, a_n, u_{n+1}, partial v_{n+1}, φ_{n+1}
    j = j0 + ty
    i = i0 + tx
    d2 = 0.0
    if j <= ny - 2 and i <= nx - 2:
        dxx = sS[0, ty + 1, tx + 1] - sS[0, ty + 1, tx] + sS[0, ty, tx + 1] - sS[0, ty, tx]
        dxy = sS[1, ty + 1, tx + 1] - sS[1, ty, tx + 1] + sS[1, ty + 1, tx] - sS[1, ty, tx]
        dyx = sS[2, ty + 1, tx + 1] - sS[2, ty + 1, tx] + sS[2, ty, tx + 1] - sS[2, ty, tx]
        dyy = sS[3, ty + 1, tx + 1] - sS[3, ty, tx + 1] + sS[3, ty + 1, tx] - sS[3, ty, tx]
        fx = (dxx + dxy) * inv
        fy = (dyx + dyy) * inv
        p0 = sP0[ty + 2, tx + 2]
        p1 = sP1[ty + 1, tx + 1]
        g0, dg, w0, dw = degr_fn(p0)
        f0, df0 = kin_fn(g0, dg, g_delta)
        g, dg, w, dw = degr_fn(p1)
        f1, df1 = kin_fn(g, dg, g_delta)
        rate = (f1 - f0) / dt
        vx = sVx[ty + 1, tx + 1]
        vy = sVy[ty + 1, tx + 1]
        et = eta[i]
        dmx = et * ((sVx[ty + 1, tx + 2] + sVx[ty + 1, tx] + sVx[ty + 2, tx + 1] + sVx[ty, tx + 1] - 4.0 * vx) / h2)
        dmy = et * ((sVy[ty + 1, tx + 2] + sVy[ty + 1, tx] + sVy[ty + 2, tx + 1] + sVy[ty, tx + 1] - 4.0 * vy) / h2)
        anx = (fx - rate * vx) / f1 + dmx
        any_ = (fy - rate * vy) / f1 + dmy
        apx = f64(acc[0, j, i])
        apy = f64(acc[1, j, i])
        ux1 = store(beeman_u(sUx[ty + 2, tx + 2], vx, anx, apx, dt, dt6))
        uy1 = store(beeman_u(sUy[ty + 2, tx + 2], vy, any_, apy, dt, dt6))
        # v_{n+1} = v_n + (5 ã + 8 a_n − a_{n−1}) Δt/12, ã = ∇·P_{n+1}/f1 + (a_n − ∇·P_n/f1);
        # pass 2 adds the ∇·P_{n+1} term
        vx1 = store(beeman_v(vx, anx - fx / f1, anx, apx, dt12))
        vy1 = store(beeman_v(vy, any_ - fy / f1, any_, apy, dt12))
        ph = store(p1)
        s1[0, j, i] = ph
        s1[1, j, i] = ux1
        s1[2, j, i] = uy1
        s1[3, j, i] = vx1
        s1[4, j, i] = vy1
        acc[0, j, i] = anx
        acc[1, j, i] = any_
        if i == 1 and left_m:
            s1[0, j, 0] = ph
            s1[1, j, 0] = ux1
            s1[2, j, 0] = uy1
            acc[0, j, 0] = anx
            acc[1, j, 0] = any_
        if i == nx - 2 and right_m:
            s1[0, j, nx - 1] = ph
            s1[1, j, nx - 1] = ux1
            s1[2, j, nx - 1] = uy1
            acc[0, j, nx - 1] = anx
            acc[1, j, nx - 1] = any_
        # the energy the φ update released here (reference.booked_dissipation, Δ² aside): the local
        # part, and the edges to the left and below (and to the right / above on the last interior
        # column / row); a mirrored column's φ_{n+1} is its interior neighbour's
        e_node = 0.25 * (sE[ty + 1, tx + 1] + sE[ty + 1, tx + 2] + sE[ty + 2, tx + 1] + sE[ty + 2, tx + 2])
        d2 = released_local(g0, g, w0, w, f0, 1.0 / f1, f1, e_node, e_c, vx * vx + vy * vy)
        q1 = p1 if (i == 1 and left_m) else sP1[ty + 1, tx]
        q0 = sP0[ty + 2, tx + 1]
        ee = (p1 - q1) * (p1 - q1) - (p0 - q0) * (p0 - q0)
        q1 = sP1[ty, tx + 1]
        q0 = sP0[ty + 1, tx + 2]
        ee += (p1 - q1) * (p1 - q1) - (p0 - q0) * (p0 - q0)
        if i == nx - 2:
            q1 = p1 if right_m else sP1[ty + 1, tx + 2]
            q0 = sP0[ty + 2, tx + 3]
            ee += (q1 - p1) * (q1 - p1) - (q0 - p0) * (q0 - p0)
        if j == ny - 2:
            q1 = sP1[ty + 2, tx + 1]
            q0 = sP0[ty + 3, tx + 2]
            ee += (q1 - p1) * (q1 - p1) - (q0 - p0) * (q0 - p0)
        d2 -= hk * ee

    # 7. the block's share of the released energy, tree-reduced in a fixed order, accumulated in its own slot
    sRed[tid] = d2
    cuda.syncthreads()
    half = NT // 2
    while half > 0:
        if tid < half:
            sRed[tid] += sRed[tid + half]
        cuda.syncthreads()
        half //= 2
    if tid == 0:
        bid = cuda.blockIdx.y * cuda.gridDim.x + cuda.blockIdx.x
        part[bid] += sRed[0]

@cuda.jit(**_KOPTS)
def pass2(s1, cst):
    """Pass 2 of one step: the second force from s1 (φ_{n+1}, u_{n+1}); completes v_{n+1} in s1."""
    tx = cuda.threadIdx.x
    ty = cuda.threadIdx.y
    tid = ty * BX + tx
    ny = s1.shape[1]
    nx = s1.shape[2]
    i0 = 1 + cuda.blockIdx.x * BX
    j0 = 1 + cuda.blockIdx.y * BY
    dt = cst[0]
    h = cst[1]
    g_delta = cst[5]
    j_min = cst[6]
    left_m = cst[7] > 0.5
    right_m = cst[8] > 0.5
    inv = 0.5 / h
    c5 = 5.0 * dt / 12.0

    sUx = cuda.shared.array((H2, W2), f64)
    sUy = cuda.shared.array((H2, W2), f64)
    sP = cuda.shared.array((H2, W2), f64)
    sG = cuda.shared.array((H2, W2), f64)
    sS = cuda.shared.array((4, HS, WS), f64)

    # 1. u_{n+1}, φ_{n+1}, g(φ_{n+1}) on nodes [-1, B]
    for k in range(tid, H2 * W2, NT):
        r = k // W2
        c = k - r * W2
        j = j0 - 1 + r
        i = i0 - 1 + c
        if j >= 0 and j < ny and i >= 0 and i < nx:
            p = f64(s1[0, j, i])
            sUx[r, c] = s1[1, j, i]
            sUy[r, c] = s1[2, j, i]
        else:
            p = 1.0
            sUx[r, c] = 0.0
            sUy[r, c] = 0.0
        sP[r, c] = p
        g, dg, w, dw = degr_fn(p)
        sG[r, c] = g
    cuda.syncthreads()

    # 2. g_e ∂e/∂F(u_{n+1}) on elements [-1, B-1]; corners (r.., c..) of region 1
    for k in range(tid, HS * WS, NT):
        r = k // WS
        c = k - r * WS
        Fxx, Fxy, Fyx, Fyy = tile_F(sUx, sUy, r, c, inv)
        ge = 0.25 * (sG[r, c] + sG[r, c + 1] + sG[r + 1, c] + sG[r + 1, c + 1])
        Pxx, Pxy, Pyx, Pyy = stress_fn(Fxx, Fxy, Fyx, Fyy, j_min)
        sS[0, r, c] = ge * Pxx
        sS[1, r, c] = ge * Pxy
        sS[2, r, c] = ge * Pyx
        sS[3, r, c] = ge * Pyy
    cuda.syncthreads()

    # 3. own node: v_{n+1} += 5Δt/12 ∇·P_{n+1}/f1
    j = j0 + ty
    i = i0 + tx
    if j <= ny - 2 and i <= nx - 2:
        dxx = sS[0, ty + 1, tx + 1] - sS[0, ty + 1, tx] + sS[0, ty, tx + 1] - sS[0, ty, tx]
        dxy = sS[1, ty + 1, tx + 1] - sS[1, ty, tx + 1] + sS[1, ty + 1, tx] - sS[1, ty, tx]
        dyx = sS[2, ty + 1, tx + 1] - sS[2, ty + 1, tx] + sS[2, ty, tx + 1] - sS[2, ty, tx]
        dyy = sS[3, ty + 1, tx + 1] - sS[3, ty, tx + 1] + sS[3, ty + 1, tx] - sS[3, ty, tx]
        g, dg, w, dw = degr_fn(sP[ty + 1, tx + 1])
        f1, df1 = kin_fn(g, dg, g_delta)
        vx1 = store(f64(s1[3, j, i]) + c5 * ((dxx + dxy) * inv / f1))
        vy1 = store(f64(s1[4, j, i]) + c5 * ((dyx + dyy) * inv / f1))
        s1[3, j, i] = vx1
        s1[4, j, i] = vy1
        if i == 1 and left_m:
            s1[3, j, 0] = vx1
            s1[4, j, 0] = vy1
        if i == nx - 2 and right_m:
            s1[3, j, nx - 1] = vx1
            s1[4, j, nx - 1] = vy1

@cuda.jit(**_KOPTS)
def rowmin(s0, rmin):
    """rmin[j] = min over the columns of φ_n on row j (one thread per row)."""
    j = cuda.grid(1)
    if j < s0.shape[1]:
        m = 1.0
        for i in range(s0.shape[2]):
            v = f64(s0[0, j, i])
            if v < m:
                m = v
        rmin[j] = m

@cuda.jit(**_KOPTS)
def find_band(rmin, band):
    """band = [ja, jb): the interior rows within one row of a row with φ < 1 (``reference.phi_band``)."""
    if cuda.grid(1) == 0:
        ny = rmin.shape[0]
        lo = -1
        hi = -1
        for j in range(ny):
            if rmin[j] < 1.0 - PHI_BAND_TOL:
                if lo < 0:
                    lo = j
                hi = j
        ja = 0
        jb = 0
        if lo >= 0:
            ja = max(1, lo - 1)
            jb = min(ny - 1, hi + 2)
            if ja >= jb:
                ja = 0
                jb = 0
        band[0] = ja
        band[1] = jb
        band[2] = 1

@cuda.jit(**_KOPTS)
def prepare(s0, cst, band, enode, a, b):
    """On the band: e at the nodes from u_n → enode; φ_n of rows ja − 1 … jb → a and b."""
    i, j = cuda.grid(2)
    nx = s0.shape[2]
    ja = band[0]
    jb = band[1]
    if i >= nx or j < ja - 1 or j > jb or ja >= jb:
        return
    a[j, i] = s0[0, j, i]
    b[j, i] = s0[0, j, i]
    if j < ja or j >= jb or i < 1 or i > nx - 2:
        return
    inv = 0.5 / cst[1]
    j_min = cst[6]
    e = 0.0
    for dj in range(-1, 1):
        for di in range(-1, 1):
            m = j + dj
            n = i + di
            Fxx, Fxy, Fyx, Fyy = corner_F(
                f64(s0[1, m, n]), f64(s0[1, m, n + 1]), f64(s0[1, m + 1, n]), f64(s0[1, m + 1, n + 1]),
                f64(s0[2, m, n]), f64(s0[2, m, n + 1]), f64(s0[2, m + 1, n]), f64(s0[2, m + 1, n + 1]), inv)
            e += energy_fn(Fxx, Fxy, Fyx, Fyy, j_min)
    enode[j, i] = 0.25 * e

@cuda.jit(**_KOPTS)
def substep(src, dst, s0, enode, cst, band, chidt):
    """One forward-Euler φ sub-step on the band (u_n, v_n frozen): src → dst."""
    i, j = cuda.grid(2)
    nx = s0.shape[2]
    ja = band[0]
    jb = band[1]
    if j < ja or j >= jb or i < 1 or i > nx - 2:
        return
    h = cst[1]
    kappa = cst[2]
    e_c = cst[4]
    g_delta = cst[5]
    p = f64(src[j, i])
    g, dg, w, dw = degr_fn(p)
    f, df = kin_fn(g, dg, g_delta)
    lap = (f64(src[j, i + 1]) + f64(src[j, i - 1]) + f64(src[j + 1, i]) + f64(src[j - 1, i]) - 4.0 * p) / (h * h)
    vx = f64(s0[3, j, i])
    vy = f64(s0[4, j, i])
    pn = phi_euler(p, chidt, phi_rate(kappa, lap, dg, enode[j, i], dw, e_c, df, vx * vx + vy * vy))
    ph = store(pn)
    dst[j, i] = ph
    if i == 1 and cst[7] > 0.5:
        dst[j, 0] = ph
    if i == nx - 2 and cst[8] > 0.5:
        dst[j, nx - 1] = ph

