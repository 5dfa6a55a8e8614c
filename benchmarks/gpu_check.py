"""Check and time the CUDA backend on a machine with an NVIDIA GPU (driven by gpu_check.sh).

1. the card;
2. correctness: CudaStepper against CpuStepper on a strip-like state (a
   pre-stretched strip with a seed crack, left column mirrored, right column
   fixed, Kelvin damping near the right edge), a few thousand steps; max
   relative difference per field (max|gpu − cpu| / max|cpu|) and of the
   dissipation, float64 (pass/fail) and float32 (informative);
3. throughput (node-steps/s, device-resident, no transfers in the timing) at
   1024 × 1024 and 4500 × 1500 nodes in float64 and float32;
4. the card's device-to-device copy bandwidth (numba device array copy,
   counted as bytes read + bytes written);
5. the bytes-per-node-step floor 14 × itemsize (7 fields read and written
   once per step) and the fraction of the copy bandwidth reached at that floor.

A dated Markdown section is appended to benchmarks/RESULTS_GPU.md (``--out``).
``--tiny`` runs the same code on tiny sizes (for the CUDA simulator, in the tests).
Exit status: 0 all good, 1 the float64 check failed, 2 no CUDA device.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import platform
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FIELDS = ("phi", "ux", "uy", "vx", "vy", "ax", "ay")


def _log(msg: str) -> None:
    print(msg, flush=True)


def strip_state(grid, params, dtype, seed_frac: float = 0.25, w_over_gamma0: float = 4.0):
    """A strip stretched by its grips (uy linear in y), with a seed crack φ = 0 along the mid row."""
    from dynfrac.kernels.common import State
    from dynfrac.model import delta_y_from_load

    s = State.zeros(grid, np.float64)
    H = grid.height
    dy = delta_y_from_load(params, H, w_over_gamma0)
    y = np.arange(grid.ny) * grid.spacing
    s.uy[...] = (dy * (2.0 * y / H - 1.0))[:, None]
    jm = grid.ny // 2
    ncrack = max(2, int(seed_frac * grid.nx))
    s.phi[jm, :ncrack] = 0.0
    # a small smooth velocity bump ahead of the tip, so the dynamics is not symmetric
    x = np.arange(grid.nx) * grid.spacing
    xt = ncrack * grid.spacing
    s.vx[...] = 1e-3 * np.exp(-((x[None, :] - xt) ** 2 + (y[:, None] - H / 2) ** 2) / 4.0)
    s.vx[0], s.vx[-1] = 0.0, 0.0
    out = State(*(getattr(s, k).astype(dtype) for k in FIELDS))
    return out


def damping_ramp(nx: int, eta_max: float = 0.05, frac: float = 0.1) -> np.ndarray:
    n = max(1, int(frac * nx))
    eta = np.zeros(nx)
    eta[nx - n:] = eta_max * np.linspace(0.0, 1.0, n) ** 2
    return eta


def rel_diffs(a, b) -> dict[str, float]:
    out = {}
    for k in FIELDS:
        x = getattr(a, k).astype(np.float64)
        y = getattr(b, k).astype(np.float64)
        scale = float(np.max(np.abs(y)))
        out[k] = float(np.max(np.abs(x - y))) / scale if scale > 0 else float(np.max(np.abs(x - y)))
    out["dissipated"] = abs(a.dissipated - b.dissipated) / max(abs(b.dissipated), 1e-300)
    return out


def card_name(cuda) -> str:
    try:
        dev = cuda.get_current_device()
        name = getattr(dev, "name", None)
        if name is None:
            return "CUDA simulator" if _sim() else "unknown CUDA device"
        if isinstance(name, bytes):
            name = name.decode()
        cc = getattr(dev, "compute_capability", None)
        return f"{name} (cc {cc[0]}.{cc[1]})" if cc else str(name)
    except Exception as exc:  # pragma: no cover - driver-dependent
        return f"unknown ({exc})"


def _sim() -> bool:
    from dynfrac.kernels.cuda import simulator_enabled

    return simulator_enabled()


def copy_bandwidth(cuda, nbytes: int, reps: int) -> float:
    """Device-to-device copy bandwidth in B/s, counting read + write."""
    n = max(1, nbytes // 8)
    a = cuda.to_device(np.ones(n, dtype=np.float64))
    b = cuda.device_array_like(a)
    b.copy_to_device(a)
    cuda.synchronize()
    t = time.perf_counter()
    for _ in range(reps):
        b.copy_to_device(a)
    cuda.synchronize()
    el = time.perf_counter() - t
    del a, b
    return 2.0 * n * 8 * reps / el


def throughput(params, nx: int, ny: int, dtype, target_s: float, block, min_steps: int = 20,
               max_steps: int = 20000) -> dict:
    from numba import cuda

    from dynfrac.kernels.common import Boundaries, Grid
    from dynfrac.kernels.cuda import CudaStepper

    grid = Grid(nx, ny, 0.2)
    dt = 0.9 * params.stability_limits(grid.spacing).dt_max
    st = CudaStepper(params, grid, dt, Boundaries("mirror", "fixed"), damping_ramp(nx), block=block)
    s = strip_state(grid, params, dtype)
    ds = st.upload(s)
    t = time.perf_counter()
    st.advance(ds, 2 if min_steps > 1 else 1)  # compiles on first use
    cuda.synchronize()
    t_first = time.perf_counter() - t
    n_probe = max(1, min_steps // 4)
    t = time.perf_counter()
    st.advance(ds, n_probe)
    cuda.synchronize()
    probe = (time.perf_counter() - t) / n_probe
    n = int(min(max_steps, max(min_steps, target_s / max(probe, 1e-9))))
    t = time.perf_counter()
    st.advance(ds, n)
    cuda.synchronize()
    el = time.perf_counter() - t
    st.download(ds, s)
    finite = s.is_finite()
    return {"nx": nx, "ny": ny, "dtype": np.dtype(dtype).name, "steps": n, "seconds": el,
            "node_steps_per_s": grid.nodes * n / el, "ms_per_step": 1e3 * el / n, "first_call_s": t_first,
            "itemsize": np.dtype(dtype).itemsize, "finite": finite}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="tiny sizes (CUDA simulator smoke test)")
    ap.add_argument("--out", default=str(HERE / "RESULTS_GPU.md"), help="Markdown file to append to")
    ap.add_argument("--check-steps", type=int, default=None, help="steps of the CPU comparison (default 3000)")
    ap.add_argument("--tol", type=float, default=1e-8, help="float64 pass threshold (max relative difference)")
    ap.add_argument("--seconds", type=float, default=None, help="timed seconds per throughput point (default 3)")
    ap.add_argument("--budget", type=float, default=420.0, help="wall-clock budget (s); later parts are skipped")
    ap.add_argument("--block", default=None, help="threads per block, BXxBY (default 32x8; tiny: 4x2)")
    ap.add_argument("--against", choices=("cpu", "reference"), default=None,
                    help="backend the check compares with (default cpu; tiny: reference)")
    args = ap.parse_args(argv)
    t_start = time.perf_counter()

    def left() -> float:
        return args.budget - (time.perf_counter() - t_start)

    from dynfrac.kernels import BackendUnavailable
    from dynfrac.kernels.cuda import CudaStepper, ensure_available

    try:
        ensure_available()
    except BackendUnavailable as exc:
        _log(f"gpu_check: {exc}")
        return 2
    from numba import cuda

    from dynfrac.kernels.common import Boundaries, Grid
    from dynfrac.kernels.cpu import CpuStepper
    from dynfrac.kernels.reference import ReferenceStepper
    from dynfrac.model import ModelParameters

    if args.block:
        bx, by = (int(v) for v in args.block.lower().split("x"))
        block = (bx, by)
    else:
        block = (4, 2) if args.tiny else (32, 8)
    against = args.against or ("reference" if args.tiny else "cpu")
    Other = CpuStepper if against == "cpu" else ReferenceStepper
    if args.tiny:
        check_size, check_steps = (9, 7), args.check_steps or 2
        sizes = [(8, 5), (6, 7)]
        seconds, min_steps, max_steps = args.seconds or 0.01, 1, 2
        copy_bytes, copy_reps = 1 << 16, 2
    else:
        check_size, check_steps = (401, 201), args.check_steps or 3000
        sizes = [(1024, 1024), (4500, 1500)]
        seconds, min_steps, max_steps = args.seconds or 3.0, 20, 20000
        copy_bytes, copy_reps = 1 << 29, 20

    card = card_name(cuda)
    _log(f"card: {card}")
    params = ModelParameters(energy="neo-hookean", degradation="kkl", kinetic="g_delta")
    lines_check: list[str] = []
    status = 0

    # --- 2. correctness against the CPU backend ------------------------------
    nx, ny = check_size
    grid = Grid(nx, ny, 0.2)
    dt = 0.9 * params.stability_limits(grid.spacing).dt_max
    bcs = Boundaries("mirror", "fixed")
    eta = damping_ramp(nx)
    check = {}
    for dtype in (np.float64, np.float32):
        if left() < 60 and not args.tiny:
            _log(f"check {np.dtype(dtype).name}: skipped (time budget)")
            continue
        s0 = strip_state(grid, params, dtype)
        t = time.perf_counter()
        gpu = CudaStepper(params, grid, dt, bcs, eta, block=block).step(s0.copy(), check_steps)
        t_gpu = time.perf_counter() - t
        t = time.perf_counter()
        cpu = Other(params, grid, dt, bcs, eta).step(s0.copy(), check_steps)
        t_cpu = time.perf_counter() - t
        d = rel_diffs(gpu, cpu)
        worst = max(d.values())
        ok = gpu.is_finite() and worst <= (args.tol if dtype == np.float64 else 1e-2)
        verdict = "PASS" if ok else ("FAIL" if dtype == np.float64 else "WARN")
        if dtype == np.float64 and not ok:
            status = 1
        check[np.dtype(dtype).name] = (d, verdict, t_gpu, t_cpu)
        _log(f"check {np.dtype(dtype).name} {nx}x{ny}, {check_steps} steps: max rel diff {worst:.3e} {verdict} "
             f"(gpu {t_gpu:.1f} s incl. compile+transfers, {against} {t_cpu:.1f} s)")
        _log("  " + ", ".join(f"{k} {v:.2e}" for k, v in d.items()))
    if check:
        names = list(check)
        lines_check.append("| field | " + " | ".join(f"{n} rel. diff" for n in names) + " |")
        lines_check.append("|---|" + "---|" * len(names))
        for k in FIELDS + ("dissipated",):
            lines_check.append(f"| {k} | " + " | ".join(f"{check[n][0][k]:.2e}" for n in names) + " |")
        lines_check.append("| verdict | " + " | ".join(check[n][1] for n in names) + " |")

    # --- 2b. the element-consistent mass (model.mass = "element", g_δ = 1e-3) against its CPU backend ----------
    line_element = None
    if left() > 60 or args.tiny:
        from dynfrac.kernels.cpu_element import CpuElementStepper
        from dynfrac.kernels.cuda_element import CudaElementStepper

        pe = ModelParameters(energy="neo-hookean", degradation="kkl", kinetic="g_delta", mass="element", g_delta=1e-3)
        lim = pe.stability_limits(grid.spacing)
        dte = 0.9 * min(lim.elastic, lim.diffusion)
        ne = check_steps if args.tiny else min(check_steps, 1000)
        s0 = strip_state(grid, pe, np.float64)
        t = time.perf_counter()
        gpu = CudaElementStepper(pe, grid, dte, bcs, eta, block=block).step(s0.copy(), ne)
        t_gpu = time.perf_counter() - t
        OtherE = CpuElementStepper if against == "cpu" else ReferenceStepper
        cpu = OtherE(pe, grid, dte, bcs, eta).step(s0.copy(), ne)
        d = rel_diffs(gpu, cpu)
        worst = max(d.values())
        ok = gpu.is_finite() and worst <= args.tol
        status = status if ok else 1
        line_element = (f"CudaElementStepper vs {OtherE.__name__} (mass 'element', g_δ = 1e-3, Δt = {dte:.3g}), "
                        f"{nx}×{ny}, {ne} steps, float64: max rel. diff {worst:.2e} — {'PASS' if ok else 'FAIL'}")
        _log(f"check element mass: {line_element} (gpu {t_gpu:.1f} s incl. compile+transfers)")

    # --- 4. copy bandwidth -----------------------------------------------------
    bw = None
    if left() > 20 or args.tiny:
        bw = copy_bandwidth(cuda, copy_bytes, copy_reps)
        _log(f"device-to-device copy bandwidth: {bw / 1e9:.1f} GB/s (read + write, {copy_bytes >> 20} MiB array)")

    # --- 3./5. throughput ------------------------------------------------------
    rows = []
    for nx_, ny_ in sizes:
        for dtype in (np.float64, np.float32):
            if left() < 30 and not args.tiny:
                _log(f"throughput {nx_}x{ny_} {np.dtype(dtype).name}: skipped (time budget)")
                continue
            r = throughput(params, nx_, ny_, dtype, seconds, block, min_steps, max_steps)
            floor = 14 * r["itemsize"]
            r["floor_bytes"] = floor
            r["floor_GBps"] = r["node_steps_per_s"] * floor / 1e9
            r["fraction"] = (r["node_steps_per_s"] * floor / bw) if bw else float("nan")
            rows.append(r)
            _log(f"throughput {nx_}x{ny_} {r['dtype']}: {r['node_steps_per_s']:.3e} node-steps/s "
                 f"({r['ms_per_step']:.3f} ms/step, {r['steps']} steps; floor {floor} B/node-step -> "
                 f"{r['floor_GBps']:.1f} GB/s = {r['fraction']:.2f} of copy bandwidth; "
                 f"first call {r['first_call_s']:.1f} s; finite {r['finite']})")

    # --- host-side cost of a step (launch overhead), on a grid too small to keep the GPU busy ----------
    launch = None
    if left() > 15 or args.tiny:
        small = (6, 5) if args.tiny else (66, 34)
        r = throughput(params, small[0], small[1], np.float64, seconds / 3, block, min_steps, max_steps)
        launch = 1e3 * r["ms_per_step"]
        _log(f"per-step floor on a {small[0]}x{small[1]} grid (two launches, host-bound): {launch:.1f} us/step")

    # --- Markdown --------------------------------------------------------------
    now = _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
    md = [f"\n## {now} — {card}{' (tiny, simulator smoke test)' if args.tiny else ''}\n",
          f"host {platform.node()}, Python {platform.python_version()}, block {block[0]}×{block[1]}, "
          f"model neo-hookean/kkl/g_delta, Δ = 0.2, Δt = 0.9 × stability limit.\n"]
    if lines_check:
        md.append(f"\nCudaStepper vs {Other.__name__}, {check_size[0]}×{check_size[1]} strip (mirror/fixed, damped), "
                  f"{check_steps} steps; max |gpu − cpu| / max |cpu| per field:\n")
        md += [ln + "\n" for ln in lines_check]
    if line_element:
        md.append(f"\n{line_element}.\n")
    if bw:
        md.append(f"\nDevice-to-device copy bandwidth: {bw / 1e9:.1f} GB/s (read + write).\n")
    if launch is not None:
        md.append(f"\nHost-side floor of one step (two kernel launches, tiny grid): {launch:.1f} µs/step.\n")
    if rows:
        md.append("\n| nodes (nx×ny) | dtype | node-steps/s | ms/step | floor B/node-step | GB/s at floor | "
                  "fraction of copy BW |\n|---|---|---|---|---|---|---|\n")
        for r in rows:
            md.append(f"| {r['nx']}×{r['ny']} | {r['dtype']} | {r['node_steps_per_s']:.3e} | {r['ms_per_step']:.3f} | "
                      f"{r['floor_bytes']} | {r['floor_GBps']:.1f} | {r['fraction']:.2f} |\n")
        md.append("\n(The kernels move at least 21 × itemsize per node-step — pass 1 reads 7 and writes 7 fields, "
                  "pass 2 reads 5 and writes 2 — so 14/21 ≈ 0.67 is the best fraction this design can reach.)\n")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("a", encoding="utf-8") as fh:
        if out.stat().st_size == 0:
            fh.write("# CUDA backend: checks and throughput\n")
        fh.writelines(md)
    _log(f"appended to {out} ({time.perf_counter() - t_start:.1f} s total)")
    return status


if __name__ == "__main__":
    sys.exit(main())
