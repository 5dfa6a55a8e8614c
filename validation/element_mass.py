"""Element-consistent mass (issue 11 item 3): does a nodal mass built from the surrounding elements' g_e keep
g_δ → 0 (the paper's f = g) stable, and what does it change?

The paper's scheme puts the mass factor f(φ_n) at each node. With f = g a broken node (φ = 0) has no mass
while the elements around it, whose stiffness is g_e = corner mean of g, still hold the intact neighbours'
g: a node with zero mass and finite stiffness, which the explicit step cannot integrate
(``validation/vanishing_mass.md``: g_δ ≤ 3·10⁻⁴ blows up at every Δt tried). Here the node's mass factor is
instead the mean of its four elements' g_e, the weights its own stiffness is built from:

    f_n = (Σ_a w_na g(φ_a) + g_δ)/(1 + g_δ),   w = [[1, 2, 1], [2, 4, 2], [1, 2, 1]]/16 over the 3 × 3 nodes a,

so a node's mass vanishes only where all its elements' stiffness does (f → g as Δ → 0). The kinetic energy
T = ½ Σ_n f_n |v_n|² Δ² then gives the φ equation the drive ∂T/∂φ_a = ½ g′(φ_a)/(1 + g_δ) Σ_n w_na |v_n|²
(the same ½f′|v|² term with |v|² smoothed by w), the momentum equation the mass rate (f_n(φ_{n+1}) − f_n(φ_n))/Δt
and the booking its kinetic part from the same f_n.

This is an experiment on the reference backend (``ElementMassStepper`` overrides its ``node_f``,
``phi_drive_v2`` and ``booked_dissipation``), not a production option: the cpu and cuda backends do not have
it. Setup: ``validation/vanishing_mass.py``'s (161 × 81 nodes, Δ = 0.2ξ, KKL neo-Hookean, 𝒲/Γ0 = 2, an edge
crack that runs to ≈ 0.93 c_s by t ≈ 8), to t = 20 ξ/c_s.

Usage:  python validation/element_mass.py [--t-end 20] [--no-write]
Writes validation/element_mass.json and element_mass.png.
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from dynfrac.kernels import Boundaries
from dynfrac.kernels.operators import element_F
from dynfrac.kernels.reference import ReferenceStepper
from dynfrac.kernels.stencil import released_local

import vanishing_mass as vm

HERE = Path(__file__).resolve().parent
#: |v| (c_s) anywhere above which a run counts as blown up. ``vanishing_mass.py`` uses 10 c_s; here broken
#: nodes of almost no mass reach ≈ 10 c_s without diverging, so the time they pass 10 c_s is recorded apart.
V_BLOWUP = 100.0
W3 = np.array([[1.0, 2.0, 1.0], [2.0, 4.0, 2.0], [1.0, 2.0, 1.0]]) / 16.0


def smooth3(a: np.ndarray) -> np.ndarray:
    """Σ_n w_na a_n over the 3 × 3 neighbourhood of every node of the (padded) array's interior: in (ny, nx),
    out (ny − 2, nx − 2)."""
    ny, nx = a.shape
    out = np.zeros((ny - 2, nx - 2))
    for dj in range(3):
        for di in range(3):
            out += W3[dj, di] * a[dj:dj + ny - 2, di:di + nx - 2]
    return out


class ElementMassStepper(ReferenceStepper):
    """The reference scheme with the element-consistent mass factor f_n (module docstring)."""

    name = "reference-element-mass"

    def node_f(self, phi):
        gd = self.const.g_delta
        return (smooth3(self.degr(phi)[0]) + gd) / (1.0 + gd)

    def phi_drive_v2(self, vx, vy):
        v2 = np.zeros_like(vx)
        v2[1:-1, 1:-1] = vx[1:-1, 1:-1] ** 2 + vy[1:-1, 1:-1] ** 2  # interior nodes carry the mass
        self._v2 = v2[1:-1, 1:-1].copy()
        return smooth3(v2)

    def booked_dissipation(self, phi0, phi1, e_node, v2):
        c, h = self.const, self.grid.spacing
        I = (slice(1, -1), slice(1, -1))
        g0, _, w0, _ = self.degr(phi0[I])
        g1, _, w1, _ = self.degr(phi1[I])
        f0, f1 = self.node_f(phi0), self.node_f(phi1)
        zero = np.zeros_like(g0)
        local = (released_local.py_func(g0, g1, w0, w1, zero, zero, zero, e_node, c.e_c, zero)
                 + 0.5 * self._v2 * f0 * (f1 - f0) / f1)
        grad = float(np.sum(np.diff(phi1[1:-1], axis=1) ** 2 - np.diff(phi0[1:-1], axis=1) ** 2)
                     + np.sum(np.diff(phi1[:, 1:-1], axis=0) ** 2 - np.diff(phi0[:, 1:-1], axis=0) ** 2))
        return float(np.sum(local)) * h * h - 0.5 * c.kappa * grad

    def energies(self, s) -> dict:
        """T with this mass; U as in ``operators.discrete_energies`` (μξ²)."""
        from dynfrac.kernels.operators import discrete_energies
        e = discrete_energies(s, self.params, self.grid)
        I = (slice(1, -1), slice(1, -1))
        e["T"] = 0.5 * float(np.sum(self.node_f(s.phi) * (s.vx[I] ** 2 + s.vy[I] ** 2))) * self.grid.spacing ** 2
        return e


def _nodal_energies(st, s) -> dict:
    from dynfrac.kernels.operators import discrete_energies
    return discrete_energies(s, st.params, st.grid)


def run(mass: str, g_delta: float, dt: float, t_end: float) -> dict:
    params = vm.params_for(g_delta)
    s, _ = vm.initial_state(params)
    cls = ElementMassStepper if mass == "element" else ReferenceStepper
    st = cls(params, vm.GRID, dt, Boundaries("mirror", "fixed"), check_stability=False)
    st.params = params
    k = max(1, int(round(vm.SAMPLE / dt)))
    nsamp = int(round(t_end / (k * dt)))
    times, tips = [0.0], [vm.tip_x(s.phi)]
    energy = ElementMassStepper.energies if mass == "element" else _nodal_energies
    e0 = energy(st, s)
    ledger = [0.0]  # (T + U + D)(t) − (T + U)(0), μξ²: zero for an exact energy identity
    vmax_broken, min_J, t_bad, t_fast = 0.0, math.inf, math.nan, math.nan
    t0 = time.perf_counter()
    for n in range(nsamp):
        st.step(s, k)
        t = (n + 1) * k * dt
        v = np.hypot(s.vx, s.vy)
        if not s.is_finite() or float(v.max()) > V_BLOWUP:
            t_bad = t
            break
        if math.isnan(t_fast) and float(v.max()) > vm.V_BLOWUP:
            t_fast = t
        broken = s.phi < 0.1
        if broken.any():
            vmax_broken = max(vmax_broken, float(v[broken].max()))
        Fxx, Fxy, Fyx, Fyy = element_F(s.ux, s.uy, vm.GRID.spacing)
        min_J = min(min_J, float((Fxx * Fyy - Fxy * Fyx).min()))
        times.append(t)
        tips.append(vm.tip_x(s.phi))
        e = energy(st, s)
        ledger.append(e["T"] + e["U"] + s.dissipated - e0["T"] - e0["U"])
    ok = math.isnan(t_bad)
    return {"mass": mass, "g_delta": g_delta, "dt": dt, "blew_up": not ok, "t_blowup": None if ok else t_bad,
            "t_v_above_10": None if math.isnan(t_fast) else t_fast, "vmax": float(np.nanmax(np.hypot(s.vx, s.vy))),
            "vmax_broken": vmax_broken, "min_J": min_J,
            "tip_end": tips[-1] if ok else None,
            "area": float((s.phi < 0.5).sum()) * vm.GRID.spacing ** 2 if ok else None,
            "times": times, "tips": tips, "ledger": ledger,
            "ledger_max": float(np.max(np.abs(ledger))), "U0": e0["U"], "wall_s": time.perf_counter() - t0}


CASES = (("nodal", 1e-2, 8e-4), ("nodal", 1e-3, 8e-4), ("element", 1e-2, 8e-4), ("element", 1e-3, 8e-4),
         ("element", 1e-4, 8e-4), ("element", 1e-6, 8e-4), ("element", 1e-6, 2.4e-3))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--only", type=int, nargs="*", help="indices into CASES")
    a = ap.parse_args(argv)
    out = []
    for i, (mass, gd, dt) in enumerate(CASES):
        if a.only and i not in a.only:
            continue
        r = run(mass, gd, dt, a.t_end)
        out.append(r)
        print(f"{mass:8s} g_δ={gd:.0e} Δt={dt:.1e}: blew up {r['blew_up']} (t {r['t_blowup']}; |v| > 10 at {r['t_v_above_10']}), "
              f"max broken |v| {r['vmax_broken']:.3g}, min J {r['min_J']:.3g}, tip end {r['tip_end']}, "
              f"area {r['area']}, energy ledger max {r['ledger_max']:.3g} of U0 {r['U0']:.4g}, {r['wall_s']:.0f} s", flush=True)
    if not a.no_write:  # merged by case: a run of some cases replaces those and keeps the others
        path = HERE / "element_mass.json"
        key = lambda r: (r["mass"], r["g_delta"], r["dt"])  # noqa: E731
        old = {key(r): r for r in json.loads(path.read_text())} if path.exists() else {}
        old.update({key(r): r for r in out})
        path.write_text(json.dumps([old[k] for k in sorted(old)], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
