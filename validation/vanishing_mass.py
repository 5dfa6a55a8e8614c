"""Vanishing-mass study: stability and tip history versus the kinetic floor g_δ and Δt.

SPEC "What the paper leaves open / Vanishing mass": with f = g the broken region is nearly
massless and the explicit step blows up; the default kinetic degradation is
f(φ; g_δ) = (g + g_δ)/(1 + g_δ). This script measures, on a self-contained small crack
problem, for g_δ ∈ {1e-6, 1e-4, 1e-3, 1e-2} × Δt ∈ {2e-4, 4e-4, 8e-4, 1.6e-3, 3.2e-3}:

* whether the run blows up (non-finite fields, or |v| > 10 c_s anywhere) and when;
* the largest |v| reached by broken nodes (φ < 0.1);
* the crack advance: tip history x_tip(t) (sub-grid, φ = ½ on the crack line) and the
  area where φ < ½ at the end;

and compares the observed stability boundary with ModelParameters.stability_limits().

Setup: 161 × 81 nodes, Δ = 0.2 ξ (W = 32 ξ, H = 16 ξ); KKL + neo-Hookean, e_c = 0.1, β = 0.28;
an edge crack on the centre line y = 0 from the left edge to x = W/4, φ = max(0, tanh((d − ¼)/1))
with d the distance to the crack segment (φ = 0 on the three centre rows); uniaxial tension
u_y = ε y with ε from 𝒲/Γ0 = 2 (ε = 0.1428), u_x = 0, v = 0; top/bottom rows fixed (grips),
left column mirror, right column fixed. Run to t = 20 ξ/c_s with CpuStepper(check_stability=False).

Usage:  python validation/vanishing_mass.py [--t-end 20] [--out validation] [--threads N]
Prints a Markdown table and writes vanishing_mass.png; ≈ 8–11 min on 2 shared cores.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

from dynfrac.kernels import Boundaries, Grid, State
from dynfrac.kernels.cpu import CpuStepper
from dynfrac.kernels.operators import element_F
from dynfrac.model import ModelParameters, delta_y_from_load

GRID = Grid(161, 81, 0.2)
G_DELTAS = (1e-6, 1e-4, 1e-3, 1e-2)
DTS = (2e-4, 4e-4, 8e-4, 1.6e-3, 3.2e-3)
# extra runs: bracket the g_δ threshold at the default Δt, and run g_δ = 1e-6 at the accepted Δt
EXTRA = ((3e-4, 8e-4), (3e-3, 8e-4), (1e-6, 9e-5))
W_OVER_GAMMA0 = 2.0
V_BLOWUP = 10.0
SAMPLE = 0.25  # ξ/c_s between measurements


def params_for(g_delta: float) -> ModelParameters:
    # below G_DELTA_MIN on purpose: this study is what that bound comes from
    return ModelParameters(energy="neo-hookean", degradation="kkl", kinetic="g_delta", g_delta=g_delta,
                           e_c=0.1, beta=0.28, allow_unstable_g_delta=True)


def initial_state(params: ModelParameters) -> tuple[State, float]:
    H, W, h = GRID.height, GRID.width, GRID.spacing
    strain = 2.0 * delta_y_from_load(params, H, W_OVER_GAMMA0) / H
    y = (np.arange(GRID.ny) * h)[:, None] - 0.5 * H
    x = (np.arange(GRID.nx) * h)[None, :]
    s = State.zeros(GRID)
    s.uy[...] = strain * y + 0.0 * x
    x0 = 0.25 * W
    d = np.where(x < x0, np.abs(y), np.hypot(x - x0, y))
    s.phi[...] = np.maximum(0.0, np.tanh((d - 0.25) / 1.0))
    return s, strain


def tip_x(phi: np.ndarray) -> float:
    """Most advanced φ = ½ crossing on the centre row (linear interpolation); NaN if none."""
    row = phi[GRID.ny // 2]
    idx = np.nonzero(row < 0.5)[0]
    if idx.size == 0:
        return math.nan
    i = int(idx.max())
    if i + 1 >= row.size:
        return i * GRID.spacing
    a, b = row[i], row[i + 1]
    return (i + (0.5 - a) / (b - a)) * GRID.spacing


def run(g_delta: float, dt: float, t_end: float) -> dict:
    params = params_for(g_delta)
    s, strain = initial_state(params)
    st = CpuStepper(params, GRID, dt, Boundaries("mirror", "fixed"), check_stability=False)
    k = max(1, int(round(SAMPLE / dt)))
    nsamp = int(round(t_end / (k * dt)))
    times, tips = [0.0], [tip_x(s.phi)]
    vmax_broken = 0.0
    t_fast = t_nan = t_inv = math.nan
    min_J = math.inf
    t0 = time.perf_counter()
    for n in range(nsamp):
        st.step(s, k)
        t = (n + 1) * k * dt
        if not s.is_finite():
            t_nan = t
            break
        v = np.hypot(s.vx, s.vy)
        broken = s.phi < 0.1
        if broken.any():
            vmax_broken = max(vmax_broken, float(v[broken].max()))
        if math.isnan(t_fast) and float(v.max()) > V_BLOWUP:
            t_fast = t
        Fxx, Fxy, Fyx, Fyy = element_F(s.ux, s.uy, GRID.spacing)
        mj = float((Fxx * Fyy - Fxy * Fyx).min())
        min_J = min(min_J, mj)
        if math.isnan(t_inv) and mj < 0.0:
            t_inv = t
        times.append(t)
        tips.append(tip_x(s.phi))
    finite = math.isnan(t_nan)
    lim = params.stability_limits(GRID.spacing)
    return {
        "g_delta": g_delta,
        "dt": dt,
        "strain": strain,
        "t_nan": t_nan,
        "t_fast": t_fast,
        "t_inverted": t_inv,
        "min_J": min_J,
        "phi": s.phi.copy() if finite else None,
        "blew_up": (not finite) or not math.isnan(t_fast),
        "vmax_broken": vmax_broken,
        "area": float((s.phi < 0.5).sum()) * GRID.spacing**2 if finite else math.nan,
        "tip_end": tips[-1] if finite else math.nan,
        "times": np.array(times),
        "tips": np.array(tips),
        "limit_light": lim.light_mass,
        "limit_max": lim.dt_max,
        "accepted": dt <= 0.9 * lim.dt_max,
        "wall": time.perf_counter() - t0,
    }


def tip_difference(a: dict, b: dict) -> float:
    """max_t |x_a(t) − x_b(t)| in units of Δ over the common sample times (both runs finite)."""
    n = min(len(a["times"]), len(b["times"]))
    ta, tb = a["times"][:n], b["times"][:n]
    if n < 2 or not np.allclose(ta, tb):
        tb_i = np.interp(ta, b["times"], b["tips"])
        return float(np.nanmax(np.abs(a["tips"][:n] - tb_i))) / GRID.spacing
    return float(np.nanmax(np.abs(a["tips"][:n] - b["tips"][:n]))) / GRID.spacing


def fmt_t(t: float) -> str:
    return "—" if math.isnan(t) else f"{t:.2f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--out", default=os.path.dirname(os.path.abspath(__file__)))
    ap.add_argument("--threads", type=int, default=0,
                    help="Numba threads (0: Numba's default). On a shared, oversubscribed machine 1 is much "
                         "faster: the two prange barriers per step stall when a thread is descheduled.")
    args = ap.parse_args(argv)
    if args.threads > 0:
        import numba

        numba.set_num_threads(args.threads)

    results = {}
    t_start = time.perf_counter()
    for gd, dt in [(g, d) for g in G_DELTAS for d in DTS] + list(EXTRA):
        r = run(gd, dt, args.t_end)
        results[(gd, dt)] = r
        print(f"g_delta={gd:g} dt={dt:g}: blew_up={r['blew_up']} t_nan={fmt_t(r['t_nan'])} "
              f"t_fast={fmt_t(r['t_fast'])} t_inverted={fmt_t(r['t_inverted'])} min_J={r['min_J']:.3g} "
              f"vmax_broken={r['vmax_broken']:.3g} tip={r['tip_end']:.2f} area={r['area']:.2f} "
              f"[{r['wall']:.1f} s]", flush=True)

    print()
    print(f"strain ε = {next(iter(results.values()))['strain']:.4f} (𝒲/Γ0 = {W_OVER_GAMMA0}), t_end = {args.t_end}")
    print()
    print("| g_δ | Δt | light-mass limit | Δt accepted | blew up | t(\\|v\\|>10) | t(non-finite) "
          "| t(first J<0) | min J | max broken \\|v\\| | tip x at end (ξ) | area φ<½ (ξ²) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for (gd, dt), r in results.items():
        print(f"| {gd:g} | {dt:g} | {r['limit_light']:.3g} | {'yes' if r['accepted'] else 'no'} | "
              f"{'**yes**' if r['blew_up'] else 'no'} | {fmt_t(r['t_fast'])} | {fmt_t(r['t_nan'])} | "
              f"{fmt_t(r['t_inverted'])} | {r['min_J']:.3g} | "
              f"{r['vmax_broken']:.3g} | {r['tip_end']:.2f} | {r['area']:.2f} |")

    print()
    print("Tip-history differences, max_t |Δx_tip| / Δ (only pairs where both runs stayed finite):")
    pairs = [((1e-3, 8e-4), (1e-2, 8e-4)), ((1e-3, 4e-4), (1e-2, 4e-4)), ((1e-4, 8e-4), (1e-3, 8e-4)),
             ((1e-3, 2e-4), (1e-3, 8e-4)), ((1e-2, 2e-4), (1e-2, 8e-4)), ((1e-3, 8e-4), (1e-3, 1.6e-3)),
             ((1e-6, 2e-4), (1e-3, 2e-4))]
    for a, b in pairs:
        ra, rb = results[a], results[b]
        if math.isnan(ra["t_nan"]) and math.isnan(rb["t_nan"]):
            print(f"  g_δ={a[0]:g},Δt={a[1]:g}  vs  g_δ={b[0]:g},Δt={b[1]:g}: {tip_difference(ra, rb):.2f}")
        else:
            print(f"  g_δ={a[0]:g},Δt={a[1]:g}  vs  g_δ={b[0]:g},Δt={b[1]:g}: (a run blew up)")

    a, b = results[(1e-3, 8e-4)], results[(1e-2, 8e-4)]
    if a["phi"] is not None and b["phi"] is not None:
        da = (a["phi"] < 0.5).sum(axis=0) - (b["phi"] < 0.5).sum(axis=0)
        cols = np.nonzero(da)[0]
        print(f"\nφ<½ node count per column, g_δ=1e-3 minus g_δ=1e-2 (Δt=8e-4): total {int(da.sum())}, "
              f"nonzero in columns x = {cols.min() * GRID.spacing:.1f}…{cols.max() * GRID.spacing:.1f} ξ"
              if cols.size else "\nφ<½ node counts identical")
        # width of the broken band (φ<½) on a column behind the initial tip
        for xq in (2.0, 6.0, 12.0, 20.0):
            i = int(round(xq / GRID.spacing))
            print(f"  broken-band width at x = {xq:g} ξ: {(a['phi'][:, i] < 0.5).sum() * GRID.spacing:.1f} ξ (1e-3) vs "
                  f"{(b['phi'][:, i] < 0.5).sum() * GRID.spacing:.1f} ξ (1e-2)")

    _figure(results, os.path.join(args.out, "vanishing_mass.png"))
    print(f"\ntotal {time.perf_counter() - t_start:.0f} s")
    return 0


def _figure(results: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax3, ax2) = plt.subplots(1, 3, figsize=(15, 4.4))
    base = results[(1e-2, 8e-4)]
    for gd, c in zip(G_DELTAS, ("C3", "C1", "C0", "C2")):
        for dt, ls in ((8e-4, "-"), (2e-4, ":")):
            r = results[(gd, dt)]
            tag = " (non-finite)" if not math.isnan(r["t_nan"]) else (" (|v|>10)" if r["blew_up"] else "")
            ax1.plot(r["times"], r["tips"], ls, color=c, label=f"g_δ={gd:g}, Δt={dt:g}{tag}")
            n = min(len(r["times"]), len(base["times"]))
            ax3.plot(r["times"][:n], (r["tips"][:n] - base["tips"][:n]) / GRID.spacing, ls, color=c)
    ax1.set_xlabel("t (ξ/c_s)")
    ax1.set_ylabel("tip x (ξ)")
    ax1.set_title("tip history on the crack line")
    ax1.legend(fontsize=7)
    ax3.set_xlabel("t (ξ/c_s)")
    ax3.set_ylabel("(x_tip − x_tip[g_δ=1e-2, Δt=8e-4]) / Δ")
    ax3.set_title("tip difference in grid spacings")
    ax3.set_ylim(-1.0, 1.0)

    gds = np.array(G_DELTAS)
    for (gd, dt), r in results.items():
        if not math.isnan(r["t_nan"]):
            ax2.plot(gd, dt, "x", color="C3", ms=9, mew=2)
        elif r["blew_up"]:
            ax2.plot(gd, dt, "^", color="C1", ms=8)
        else:
            ax2.plot(gd, dt, "o", color="C2", ms=8)
    gg = np.logspace(-7, -1, 100)
    light = np.array([params_for(g).stability_limits(GRID.spacing).light_mass for g in gg])
    diff = params_for(1e-3).stability_limits(GRID.spacing).diffusion
    ax2.loglog(gg, light, "k-", label="light-mass limit (computed)")
    ax2.axhline(diff, color="k", ls="--", label="diffusion limit Δ²/(4χκ)")
    ax2.set_xlim(gds.min() / 3, gds.max() * 3)
    ax2.set_xlabel("g_δ")
    ax2.set_ylabel("Δt (ξ/c_s)")
    ax2.set_title("o finite, |v|≤10   ^ finite, |v|>10   x non-finite")
    ax2.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(main())
