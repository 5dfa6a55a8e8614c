"""CUDA kernels of the element-consistent mass (``model.mass = "element"``; ``dynfrac.kernels.cuda_element``).

A kernel template, like ``cuda_kernels.py``: ``energy_fn``, ``stress_fn``, ``degr_fn``, ``kin_fn`` are module
globals that ``dynfrac.kernels.cache`` binds (the model functions themselves, which numba-cuda compiles for the
device) in a generated copy compiled with ``cache=True``. Each kernel mirrors one pass of
``cpu_element_kernels`` — itself one stage of ``ReferenceStepper._one`` with the element mass — with the same
point operators (``dynfrac.kernels.stencil``) and the sums in the same order, one thread per node or element
(2-D launches, x along the contiguous axis), or one thread per row where a row is summed (the booking) or the
left/right columns take their rule after the interior is written. Arrays: (ny, nx) node arrays, (ny − 1, nx − 1)
element arrays, P⁰ as one (4, ny − 1, nx − 1) array; work arrays float64, state arrays float32 or float64 (read
as float64, written in their own precision: the reference's rounding points). The damaged band
(``reference.phi_band``) is found on the device (``row_minima``, ``find_band``) and the band kernels read it
from ``band`` = [ja, jb, on], so a step needs no host transfer.
"""
from __future__ import annotations

from numba import cuda  # module global: the simulator swaps it inside kernels

from .common import PHI_BAND_TOL
from .stencil import beeman_u, beeman_v, column_rule, corner_F, phi_euler, phi_rate, released_local

BIND_AS_IS = True  # the model functions themselves (numba-cuda compiles them for the device)
#: bound in the generated module (``dynfrac.kernels.cache.kernel_module``)
energy_fn = stress_fn = degr_fn = kin_fn = None

_KOPTS = dict(fastmath=False)


@cuda.jit(**_KOPTS)
def elements(ux, uy, inv, j_min, with_energy, E, P):
    """Element centres: P⁰ = ∂e/∂F(F) → P[0..3] (xx, xy, yx, yy) and (``with_energy``) e(F) → E."""
    i, m = cuda.grid(2)
    if m < P.shape[1] and i < P.shape[2]:
        Fxx, Fxy, Fyx, Fyy = corner_F(
            float(ux[m, i]), float(ux[m, i + 1]), float(ux[m + 1, i]), float(ux[m + 1, i + 1]),
            float(uy[m, i]), float(uy[m, i + 1]), float(uy[m + 1, i]), float(uy[m + 1, i + 1]), inv)
        if with_energy:
            E[m, i] = energy_fn(Fxx, Fxy, Fyx, Fyy, j_min)
        a, b, c, d = stress_fn(Fxx, Fxy, Fyx, Fyy, j_min)
        P[0, m, i] = a
        P[1, m, i] = b
        P[2, m, i] = c
        P[3, m, i] = d


@cuda.jit(**_KOPTS)
def degradation(phi, G):
    """G = g(φ) at every node."""
    i, j = cuda.grid(2)
    if j < phi.shape[0] and i < phi.shape[1]:
        G[j, i] = degr_fn(float(phi[j, i]))[0]


@cuda.jit(device=True, inline=True)
def _ge(G, m, i):
    """g_e of element (m, i): the corner mean of g, in ``operators.corner_mean``'s order."""
    return 0.25 * (G[m, i] + G[m, i + 1] + G[m + 1, i] + G[m + 1, i + 1])


@cuda.jit(device=True, inline=True)
def _interior(A, j, i):
    return 0 < j < A.shape[0] - 1 and 0 < i < A.shape[1] - 1


@cuda.jit(**_KOPTS)
def node_mass(G, g_delta, F):
    """F = f_n at the interior nodes: kin(ḡ_n), ḡ_n the node mean of the elements' g_e (``operators.mass_factor``)."""
    i, j = cuda.grid(2)
    if _interior(G, j, i):
        gbar = 0.25 * ((_ge(G, j - 1, i - 1) + _ge(G, j - 1, i)) + _ge(G, j, i - 1) + _ge(G, j, i))
        F[j, i] = kin_fn(gbar, 0.0, g_delta)[0]


@cuda.jit(**_KOPTS)
def drive(vx, vy, E, EN, V2D):
    """Interior nodes: EN = the node mean of the element energies; V2D = the element mass's |v|² of the φ drive
    (``ReferenceStepper.phi_drive_v2``; boundary nodes count as 0)."""
    i, j = cuda.grid(2)
    ny, nx = vx.shape
    if _interior(vx, j, i):
        EN[j, i] = 0.25 * (E[j - 1, i - 1] + E[j - 1, i] + E[j, i - 1] + E[j, i])
        acc = 0.0
        for m in range(j - 1, j + 1):
            for n in range(i - 1, i + 1):
                c = 0.0
                for q in range(m, m + 2):
                    for p in range(n, n + 2):
                        if 0 < q < ny - 1 and 0 < p < nx - 1:
                            a = float(vx[q, p])
                            b = float(vy[q, p])
                            c += a * a + b * b
                acc += 0.25 * c
        V2D[j, i] = 0.25 * acc


@cuda.jit(**_KOPTS)
def row_minima(phi, rmin):
    """rmin[j] = min over the columns of φ on row j (one thread per row)."""
    j = cuda.grid(1)
    if j < phi.shape[0]:
        m = 1.0
        for i in range(phi.shape[1]):
            v = float(phi[j, i])
            if v < m:
                m = v
        rmin[j] = m


@cuda.jit(**_KOPTS)
def find_band(rmin, band):
    """band = [ja, jb, 1]: ``common.band_from_row_minima`` of rmin, [0, 0, 1] when there is none (one thread)."""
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


@cuda.jit(device=True, inline=True)
def _phi_node(src, dst, j, i, kap, chidt, EN, V2D, e_c, g_delta, ih2):
    p = float(src[j, i])
    g, dg, w, dw = degr_fn(p)
    f, df = kin_fn(g, dg, g_delta)
    lap = (float(src[j, i + 1]) + float(src[j, i - 1]) + float(src[j + 1, i]) + float(src[j - 1, i]) - 4.0 * p) * ih2
    dst[j, i] = phi_euler(p, chidt, phi_rate(kap, lap, dg, EN[j, i], dw, e_c, df, V2D[j, i]))


@cuda.jit(**_KOPTS)
def phi_step(src, dst, band, substeps, kappa, chidt, EN, V2D, e_c, g_delta, ih2):
    """The step's φ update on the interior nodes (forward Euler, irreversibility, φ ≥ 0) from ``src`` → ``dst``:
    κ∇²φ on every row with one sub-step, else only on the band's rows (``ReferenceStepper._one``)."""
    i, j = cuda.grid(2)
    if _interior(src, j, i):
        kap = kappa if (substeps == 1 or (band[0] <= j and j < band[1])) else 0.0
        _phi_node(src, dst, j, i, kap, chidt, EN, V2D, e_c, g_delta, ih2)


@cuda.jit(**_KOPTS)
def phi_substep(src, dst, band, kappa, chidt, EN, V2D, e_c, g_delta, ih2):
    """One φ sub-step (u, v frozen) on the interior nodes of the band's rows [ja, jb), ``src`` → ``dst``."""
    i, j = cuda.grid(2)
    if band[0] <= j and j < band[1] and 0 < i < src.shape[1] - 1:
        _phi_node(src, dst, j, i, kappa, chidt, EN, V2D, e_c, g_delta, ih2)


@cuda.jit(**_KOPTS)
def phi_columns(dst, src, band, on_band, mirror_l, mirror_r):
    """The left/right columns of ``dst``'s interior rows (the band's rows if ``on_band``) by their rule, the
    held values from ``src`` (one thread per row, after the interior is written)."""
    j = cuda.grid(1)
    ny, nx = dst.shape
    inside = (band[0] <= j and j < band[1]) if on_band else (0 < j and j < ny - 1)
    if inside:
        k = nx - 1
        dst[j, 0] = column_rule(mirror_l, dst[j, 1], src[j, 0])
        dst[j, k] = column_rule(mirror_r, dst[j, k - 1], src[j, k])


@cuda.jit(**_KOPTS)
def band_load(phi, a, b, band):
    """The sub-steps' start: a = φ on rows ja − 1 … jb, and b = φ on the held rows ja − 1 and jb."""
    i, j = cuda.grid(2)
    ja, jb = band[0], band[1]
    if ja < jb and ja - 1 <= j and j <= jb and i < phi.shape[1]:
        a[j, i] = phi[j, i]
        if j == ja - 1 or j == jb:
            b[j, i] = phi[j, i]


@cuda.jit(**_KOPTS)
def band_store(a, phi1, band):
    """φ_{n+1} of the band's rows [ja, jb) = the last sub-step's ``a``."""
    i, j = cuda.grid(2)
    if band[0] <= j and j < band[1] and i < a.shape[1]:
        phi1[j, i] = a[j, i]


@cuda.jit(**_KOPTS)
def booking(phi0, phi1, vx, vy, G0, G1, F0, F1, EN, e_c, red):
    """red[j] = node row j's part of ``ReferenceStepper.booked_dissipation`` (Δ² and ½κ aside): (local, grad),
    as ``cpu_element_kernels.booking`` (one thread per row)."""
    j = cuda.grid(1)
    ny, nx = phi0.shape
    if j < ny:
        s = 0.0
        e = 0.0
        if 0 < j and j < ny - 1:
            for i in range(1, nx - 1):
                w0 = degr_fn(float(phi0[j, i]))[2]
                w1 = degr_fn(float(phi1[j, i]))[2]
                a = float(vx[j, i])
                b = float(vy[j, i])
                f1 = F1[j, i]
                s += released_local(G0[j, i], G1[j, i], w0, w1, F0[j, i], 1.0 / f1, f1, EN[j, i], e_c, a * a + b * b)
            for i in range(nx - 1):
                d1 = float(phi1[j, i + 1]) - float(phi1[j, i])
                d0 = float(phi0[j, i + 1]) - float(phi0[j, i])
                e += d1 * d1 - d0 * d0
        if j < ny - 1:
            for i in range(1, nx - 1):
                d1 = float(phi1[j + 1, i]) - float(phi1[j, i])
                d0 = float(phi0[j + 1, i]) - float(phi0[j, i])
                e += d1 * d1 - d0 * d0
        red[j, 0] = s
        red[j, 1] = e


@cuda.jit(**_KOPTS)
def book(red, h2, hk, total):
    """total[0] += Σ_j red[j, 0] Δ² − ½κ Σ_j red[j, 1] (rows in order; one thread): the step's booked energy."""
    if cuda.grid(1) == 0:
        s0 = 0.0
        s1 = 0.0
        for j in range(red.shape[0]):
            s0 += red[j, 0]
            s1 += red[j, 1]
        total[0] += s0 * h2 - hk * s1


@cuda.jit(device=True, inline=True)
def _div(G, P, cx, cy, j, i, inv):
    """One component of ∇·(g_e P) at interior node (j, i), P[cx], P[cy] its x and y columns
    (``cpu_element_kernels._div``)."""
    ur, ul, lr, ll = _ge(G, j, i), _ge(G, j, i - 1), _ge(G, j - 1, i), _ge(G, j - 1, i - 1)
    dx = ur * P[cx, j, i] - ul * P[cx, j, i - 1] + lr * P[cx, j - 1, i] - ll * P[cx, j - 1, i - 1]
    dy = ur * P[cy, j, i] - lr * P[cy, j - 1, i] + ul * P[cy, j, i - 1] - ll * P[cy, j - 1, i - 1]
    return (dx + dy) * inv


@cuda.jit(device=True, inline=True)
def _damp(v, eta_i, j, i, ih2):
    """η ∇²v at interior node (j, i) (``operators.laplacian``'s order)."""
    return eta_i * ((float(v[j, i + 1]) + float(v[j, i - 1]) + float(v[j + 1, i]) + float(v[j - 1, i])
                     - 4.0 * float(v[j, i])) * ih2)


@cuda.jit(**_KOPTS)
def first_force(ux, uy, vx, vy, apx, apy, G1, F0, F1, P, eta, inv, ih2, dt, ux1, uy1, ANX, ANY):
    """Interior nodes: a_n = (∇·(g_e P⁰(u_n)) − (f1 − f0)/Δt v_n)/f1 + η∇²v_n → ANX, ANY, and u_{n+1} (Beeman) →
    ux1, uy1 (their precision; the columns follow by ``u_columns``)."""
    i, j = cuda.grid(2)
    if _interior(ux, j, i):
        f1 = F1[j, i]
        rate = (f1 - F0[j, i]) * (1.0 / dt)
        vxi = float(vx[j, i])
        vyi = float(vy[j, i])
        anx = (_div(G1, P, 0, 1, j, i, inv) - rate * vxi) / f1 + _damp(vx, eta[i], j, i, ih2)
        any_ = (_div(G1, P, 2, 3, j, i, inv) - rate * vyi) / f1 + _damp(vy, eta[i], j, i, ih2)
        ANX[j, i] = anx
        ANY[j, i] = any_
        dt6 = dt * dt / 6.0
        ux1[j, i] = beeman_u(float(ux[j, i]), vxi, anx, float(apx[j, i]), dt, dt6)
        uy1[j, i] = beeman_u(float(uy[j, i]), vyi, any_, float(apy[j, i]), dt, dt6)


@cuda.jit(**_KOPTS)
def second_force(vx, vy, apx, apy, G1, F0, F1, P, eta, inv, ih2, dt, ANX, ANY, vx1, vy1):
    """Interior nodes: ã = (∇·(g_e P⁰(u_{n+1})) − (f1 − f0)/Δt v_n)/f1 + η∇²v_n, v_{n+1} (Beeman) → vx1, vy1, then
    a_{n−1} ← a_n in place (each thread reads and writes only its own node of apx, apy)."""
    i, j = cuda.grid(2)
    if _interior(vx, j, i):
        f1 = F1[j, i]
        rate = (f1 - F0[j, i]) * (1.0 / dt)
        vxi = float(vx[j, i])
        vyi = float(vy[j, i])
        atx = (_div(G1, P, 0, 1, j, i, inv) - rate * vxi) / f1 + _damp(vx, eta[i], j, i, ih2)
        aty = (_div(G1, P, 2, 3, j, i, inv) - rate * vyi) / f1 + _damp(vy, eta[i], j, i, ih2)
        dt12 = dt / 12.0
        vx1[j, i] = beeman_v(vxi, atx, ANX[j, i], float(apx[j, i]), dt12)
        vy1[j, i] = beeman_v(vyi, aty, ANY[j, i], float(apy[j, i]), dt12)
        apx[j, i] = ANX[j, i]
        apy[j, i] = ANY[j, i]


@cuda.jit(**_KOPTS)
def columns(new_x, old_x, new_y, old_y, mirror_l, mirror_r):
    """The left/right columns of two fields' interior rows by their rule (``stencil.column_rule``; the held values
    from ``old_*``, which may be ``new_*`` itself); one thread per row, after the interior is written."""
    j = cuda.grid(1)
    ny, nx = new_x.shape
    if 0 < j and j < ny - 1:
        k = nx - 1
        new_x[j, 0] = column_rule(mirror_l, new_x[j, 1], old_x[j, 0])
        new_x[j, k] = column_rule(mirror_r, new_x[j, k - 1], old_x[j, k])
        new_y[j, 0] = column_rule(mirror_l, new_y[j, 1], old_y[j, 0])
        new_y[j, k] = column_rule(mirror_r, new_y[j, k - 1], old_y[j, k])
