"""Agreement of the CPU (Numba) stepper with the NumPy reference.

Random fields on a 37 × 29 grid (φ uniform in (0.3, 1), u normal σ = 0.02,
v σ = 0.05, a σ = 0.1, damping uniform in (0, 0.5) per column), every strain
energy × degradation set, both column-rule orders, 100 steps in float64.

Reported per field: max |cpu − ref| / max |ref| (normwise relative
difference); must be ≤ 1e-12. Also: nblocks = 1 vs 5 must be bitwise equal
(fields and dissipation), and one call of ``step(s, 100)`` must equal 100
calls of ``step(s, 1)`` bitwise. Exit status 1 on any failure.

    python benchmarks/check_agreement.py [--steps N] [--tol T] [--float32] [--module FILE]

``--float32`` additionally reports (without failing) the float32 CPU path
against the float64 reference next to the float32 reference's own error.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from dynfrac.kernels.common import FIELDS, Boundaries, Grid, State
from dynfrac.kernels.cpu import CpuStepper
from dynfrac.kernels.reference import ReferenceStepper
from dynfrac.model import DEGRADATIONS, ENERGIES, ModelParameters

NX, NY = 37, 29
DT = 8e-4


def random_state(grid: Grid, seed: int, dtype=np.float64) -> tuple[State, np.ndarray]:
    rng = np.random.default_rng(seed)
    sh = grid.shape
    s = State(
        rng.uniform(0.3, 1.0, sh),
        rng.normal(0.0, 0.02, sh), rng.normal(0.0, 0.02, sh),
        rng.normal(0.0, 0.05, sh), rng.normal(0.0, 0.05, sh),
        rng.normal(0.0, 0.1, sh), rng.normal(0.0, 0.1, sh),
    )
    damping = rng.uniform(0.0, 0.5, grid.nx)
    if dtype != np.float64:
        s = State(*(getattr(s, k).astype(dtype) for k in FIELDS))
    return s, damping


def rel_diffs(a: State, b: State) -> dict[str, float]:
    out = {}
    for k in FIELDS:
        x, y = getattr(a, k).astype(np.float64), getattr(b, k).astype(np.float64)
        scale = np.max(np.abs(y))
        out[k] = float(np.max(np.abs(x - y)) / scale) if scale > 0 else float(np.max(np.abs(x - y)))
    out["dissipated"] = abs(a.dissipated - b.dissipated) / max(abs(b.dissipated), 1e-300)
    return out


def bitwise_equal(a: State, b: State) -> str:
    """'yes' (fields and dissipation), 'fields' (fields only) or 'no'."""
    if not all(np.array_equal(getattr(a, k), getattr(b, k)) for k in FIELDS):
        return "no"
    return "yes" if a.dissipated == b.dissipated else "fields"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--tol", type=float, default=1e-12)
    ap.add_argument("--float32", action="store_true")
    ap.add_argument("--module", help="load CpuStepper from this file instead of dynfrac.kernels.cpu")
    args = ap.parse_args(argv)
    global CpuStepper
    if args.module:
        import importlib.util

        spec = importlib.util.spec_from_file_location("dynfrac.kernels._cpu_candidate", args.module)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        CpuStepper = mod.CpuStepper

    grid = Grid(NX, NY, 0.2)
    ok = True
    worst = 0.0
    seed = 0
    for energy in ENERGIES:
        for degr in DEGRADATIONS:
            params = ModelParameters(energy=energy, degradation=degr)
            for bcs in (Boundaries("mirror", "fixed"), Boundaries("fixed", "mirror")):
                seed += 1
                s0, damping = random_state(grid, seed)
                ref = ReferenceStepper(params, grid, DT, bcs, damping)
                cpu1 = CpuStepper(params, grid, DT, bcs, damping, nblocks=1)
                cpu5 = CpuStepper(params, grid, DT, bcs, damping, nblocks=5)
                sr, s1, s5, ss = s0.copy(), s0.copy(), s0.copy(), s0.copy()
                ref.step(sr, args.steps)
                cpu1.step(s1, args.steps)
                cpu5.step(s5, args.steps)
                for _ in range(args.steps):
                    cpu5.step(ss, 1)
                d = rel_diffs(s1, sr)
                m = max(v for k, v in d.items() if k != "dissipated")
                worst = max(worst, m)
                bw = bitwise_equal(s1, s5)
                bs = bitwise_equal(s5, ss)
                steps_ok = s1.step == sr.step == args.steps
                good = m <= args.tol and bw == "yes" and bs == "yes" and steps_ok and d["dissipated"] <= args.tol
                ok &= good
                fields = " ".join(f"{k}={v:.1e}" for k, v in d.items())
                print(f"{energy:12s} {degr:9s} {bcs.left:6s}/{bcs.right:6s} max={m:.2e}  [{fields}]  "
                      f"nblocks 1==5: {bw}  1x{args.steps}==({args.steps}x1): {bs}  {'ok' if good else 'FAIL'}")
                if args.float32:
                    s32, _ = random_state(grid, seed, np.float32)
                    r32, c32 = s32.copy(), s32.copy()
                    ReferenceStepper(params, grid, DT, bcs, damping).step(r32, args.steps)
                    CpuStepper(params, grid, DT, bcs, damping).step(c32, args.steps)
                    er = max(v for k, v in rel_diffs(r32, sr).items() if k != "dissipated")
                    ec = max(v for k, v in rel_diffs(c32, sr).items() if k != "dissipated")
                    ecr = max(v for k, v in rel_diffs(c32, r32).items() if k != "dissipated")
                    print(f"    float32: ref32 vs ref64 {er:.2e}   cpu32 vs ref64 {ec:.2e}   cpu32 vs ref32 {ecr:.2e}")
    print(f"worst field difference {worst:.2e} (tolerance {args.tol:g}): {'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
