"""Step throughput of the ``reference`` (NumPy) and ``cpu`` (Numba) steppers.

    python benchmarks/step_throughput.py [--quick] [--no-write] [--threads N] [--bandwidth-only]

Measures, in one run:

* node-steps per second of both steppers at 512² and 1024² nodes, float64
  and float32, for the neo-Hookean and the linear energy (KKL degradation,
  kinetic g_δ, e_c = 0.1, β = 0.28, Δt = 8·10⁻⁴, Δ = 0.2), on a realistic
  state: φ = 1 with a fully broken band (φ = 0, 5 rows) along the middle
  from the left (mirror) edge to the centre, uniform strain u_y = ε (y − H/2)
  with ε = 0.02, small random v (σ = 10⁻³), a = 0, Kelvin damping ramping
  from 0 to 0.5 over the 10 % of columns next to the right (fixed) edge.
  Compile time is excluded (each stepper is warmed up first); every figure
  is the best of several repeats (the machine may be shared: compare ratios
  within one run). The cpu stepper is timed with ``step(state, 20)`` on
  Numba's threads and again on one thread (per-core efficiency, which a busy
  machine disturbs less), the reference with a few single steps;
* the machine's copy bandwidth, counted as bytes read + bytes written per
  second (a copy of N bytes counts 2N; the write-allocate reads of the
  destination are not counted, as they are not in the floor below either),
  by a parallel Numba ``prange`` copy loop (one contiguous chunk per thread,
  ordinary stores), by the same partition with each chunk copied by libc
  ``memcpy`` (non-temporal stores on large blocks) and by ``np.copyto`` (one
  thread), on two float64 arrays of 4 × the last-level cache each, at least
  1 GiB and at most 4 GiB (1 GiB with ``--quick``).
  The arrays are allocated uninitialised and first touched by a ``prange``
  fill with the copy's own partition, so each thread copies pages it mapped
  itself; best of 10 (5 with ``--quick``), repeats interleaved; the largest
  of the three is the bandwidth used below. (Before 2026-12-17 the arrays
  were at most 2 GiB / 512 MiB, first touched by the main thread, and only
  the loop and ``np.copyto`` were timed: that under-measured the bandwidth.)
  ``--bandwidth-only`` measures just this and the floor;
* the bandwidth floor: 7 fields (φ, u_x, u_y, v_x, v_y, a_x, a_y) read and
  written once per step is 14 × itemsize bytes read + written per
  node-step (112 B in float64), so the floor is bandwidth / 112 B
  node-steps/s (same read + written convention on both sides), and the
  fraction of it reached = node-steps/s × floor bytes / bandwidth;
* the cpu stepper's speed-up over the reference;
* peak memory per node: the state plus everything the stepper allocates
  (spare buffers, scratch, temporaries), traced with ``tracemalloc`` from
  the stepper's construction through its first steps.

The results table (with the machine, Numba threads and threading layer,
date, versions and load average) is written between markers into
``benchmarks/RESULTS.md`` (``--no-write``: print only). The threading layer
is Numba's choice unless ``NUMBA_THREADING_LAYER`` says otherwise.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import re
import sys
import time
import tracemalloc
from pathlib import Path

import numba
import numpy as np

from dynfrac.kernels.common import FIELDS, Boundaries, Grid, State
from dynfrac.kernels.cpu import CpuStepper
from dynfrac.kernels.reference import ReferenceStepper
from dynfrac.model import ModelParameters

DT = 8e-4
SPACING = 0.2
STRAIN = 0.02
CPU_STEPS = 20  # steps per CpuStepper.step call
MIN_COPY_BYTES = 1 << 30  # per array: well beyond any last-level cache (and the kernel's working set)
MAX_COPY_BYTES = 4 << 30
COPY_REPEATS, COPY_REPEATS_QUICK = 10, 5
from results_file import RESULTS, write_section  # noqa: E402  (benchmarks/ is the script's own directory)
BEGIN, END = "<!-- step_throughput:begin -->", "<!-- step_throughput:end -->"


# --- the benchmark state --------------------------------------------------------

def realistic_state(n: int, dtype, grid: Grid | None = None) -> tuple[Grid, State, np.ndarray, Boundaries]:
    """The benchmark state (``STATE``) on an n × n grid, or on ``grid``."""
    grid = grid or Grid(n, n, SPACING)
    ny, nx = grid.shape
    y = (np.arange(ny) - (ny - 1) / 2)[:, None] * SPACING
    rng = np.random.default_rng(12345)
    s = State.zeros(grid, np.float64)
    s.phi[ny // 2 - 2: ny // 2 + 3, : nx // 2] = 0.0
    s.uy[:] = STRAIN * y
    s.vx[:] = rng.normal(0.0, 1e-3, grid.shape)
    s.vy[:] = rng.normal(0.0, 1e-3, grid.shape)
    s = State(*(getattr(s, k).astype(dtype) for k in FIELDS))
    layer = max(1, nx // 10)
    damping = np.zeros(nx)
    damping[nx - layer:] = np.linspace(0.0, 0.5, layer)
    return grid, s, damping, Boundaries("mirror", "fixed")


PHYSICS = ("KKL degradation, kinetic g_δ, e_c = 0.1, β = 0.28, Δt = 8e-4, Δ = 0.2, "
           "columns mirror/fixed")
STATE = ("φ = 1 with a φ = 0 band (5 rows) from the left edge to the centre, u_y = 0.02 (y − H/2), "
         "v ~ N(0, 1e-3), damping 0 → 0.5 over the right 10 % of columns")


def params(energy: str) -> ModelParameters:
    return ModelParameters(energy=energy, degradation="kkl", kinetic="g_delta", e_c=0.1, beta=0.28)


# --- machine ----------------------------------------------------------------------

def cpu_model() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def last_level_cache_bytes() -> int:
    best = 0
    base = Path("/sys/devices/system/cpu/cpu0/cache")
    for d in base.glob("index*"):
        try:
            size = (d / "size").read_text().strip()
        except OSError:
            continue
        m = re.fullmatch(r"(\d+)([KMG]?)", size)
        if m:
            best = max(best, int(m.group(1)) * {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30}[m.group(2)])
    return best or (32 << 20)


@numba.njit(parallel=True, nogil=True)
def _parallel_fill(a, value, nchunks):
    """a[:] = value, chunk c of ``nchunks`` contiguous chunks by prange iteration c (first touch)."""
    n = a.size
    for c in numba.prange(nchunks):
        for k in range(c * n // nchunks, (c + 1) * n // nchunks):
            a[k] = value


@numba.njit(parallel=True, nogil=True)
def _parallel_copy(dst, src, nchunks):
    """dst[:] = src[:] with the same partition as ``_parallel_fill`` (ordinary vector stores)."""
    n = src.size
    for c in numba.prange(nchunks):
        for k in range(c * n // nchunks, (c + 1) * n // nchunks):
            dst[k] = src[k]


def _libc_memcpy():
    try:
        import ctypes

        fn = ctypes.CDLL(None).memcpy
        fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t]
        fn.restype = ctypes.c_void_p
        return fn
    except (OSError, AttributeError):  # no C library to call (e.g. Windows): skip that variant
        return None


_memcpy = _libc_memcpy()
_parallel_memcpy = None
if _memcpy is not None:
    @numba.njit(parallel=True, nogil=True)
    def _parallel_memcpy(dst, src, nchunks):
        """The same partition, each chunk copied by the C library's memcpy (which uses non-temporal
        stores on large blocks: no write-allocate reads of dst)."""
        n = src.size
        d = dst.ctypes.data
        s = src.ctypes.data
        isz = src.itemsize
        for c in numba.prange(nchunks):
            lo = c * n // nchunks
            hi = (c + 1) * n // nchunks
            _memcpy(d + lo * isz, s + lo * isz, (hi - lo) * isz)


def copy_bandwidth(nbytes: int, repeats: int) -> dict[str, float]:
    """Best bytes read + written per second (2 × array bytes per copy) of three copies of one
    float64 array of ``nbytes`` into another: a Numba ``prange`` loop (ordinary stores), the same
    partition with each chunk copied by libc ``memcpy``, and ``np.copyto`` (one thread).

    The arrays are allocated uninitialised and first touched inside a ``prange`` loop with the
    same partition as the copies (one contiguous chunk per Numba thread), so that each thread's
    pages are mapped by that thread (its NUMA node, no page faults in the timed copies). The
    repeats of the variants are interleaved, so a burst of load elsewhere hits them alike.
    """
    n = nbytes // 8
    chunks = numba.get_num_threads()
    w_src, w_dst = np.empty(1024), np.empty(1024)  # compile on small arrays
    _parallel_fill(w_src, 1.0, 4)
    _parallel_copy(w_dst, w_src, 4)
    if _parallel_memcpy is not None:
        _parallel_memcpy(w_dst, w_src, 4)
    src = np.empty(n)
    dst = np.empty(n)
    _parallel_fill(src, 1.0, chunks)
    _parallel_fill(dst, 0.0, chunks)
    fns = {"prange loop": lambda: _parallel_copy(dst, src, chunks)}
    if _parallel_memcpy is not None:
        fns["prange memcpy"] = lambda: _parallel_memcpy(dst, src, chunks)
    fns["np.copyto (1 thread)"] = lambda: np.copyto(dst, src)
    best = dict.fromkeys(fns, float("inf"))
    for fn in fns.values():
        fn()
    for _ in range(repeats):
        for name, fn in fns.items():
            t = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t)
    if not (dst[0] == 1.0 and dst[n // 2] == 1.0 and dst[-1] == 1.0):
        raise RuntimeError("copy benchmark: wrong result")
    del src, dst
    return {name: 2.0 * n * 8 / t for name, t in best.items()}


# --- timing -----------------------------------------------------------------------

def time_stepper(stepper, s: State, steps_per_call: int, repeats: int) -> float:
    """Best seconds per step over ``repeats`` calls of ``step(s, steps_per_call)``."""
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        stepper.step(s, steps_per_call)
        best = min(best, (time.perf_counter() - t) / steps_per_call)
    if not s.is_finite():
        raise RuntimeError("benchmark state blew up")
    return best


def peak_bytes(make, s: State, steps: int) -> int:
    """State bytes + peak bytes traced while building the stepper and taking ``steps`` steps."""
    state_bytes = sum(getattr(s, k).nbytes for k in FIELDS)
    tracemalloc.start()
    try:
        st = make()
        st.step(s, steps)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return state_bytes + peak


IN_CACHE_NX = 512    # row length (nodes) of both grids below, so the per-row overhead is the same in both
IN_CACHE_NY = (24, 2048)  # rows: 24 (state, spare φ and scratch ≈ 1.2 MB: in L2) against 2048 (≈ 70 MB)


def in_cache_rate(p: ModelParameters, repeats: int) -> tuple[float, float]:
    """Node-steps/s of the cpu stepper on one thread, every row in full, on a grid that fits in L2
    (``IN_CACHE_NX`` × 24 nodes, float64) and on one of the same row length that does not (× 2048 rows): their
    ratio tells the time the step spends on memory traffic from the time of its arithmetic and per-row work
    (a grid of shorter rows would mix in the per-row overhead, ≈ 1 µs per row)."""
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    out = []
    try:
        for ny in IN_CACHE_NY:
            grid = Grid(IN_CACHE_NX, ny, SPACING)
            _, s, damping, bcs = realistic_state(IN_CACHE_NX, np.float64, grid)
            st = CpuStepper(p, grid, DT, bcs, damping, nblocks=1, intact_rows=False)
            st.step(s, 5)
            steps = max(5, int(2e7 // grid.nodes))
            out.append(grid.nodes / time_stepper(st, s, steps, repeats))
    finally:
        numba.set_num_threads(threads)
    return out[0], out[1]


def copy_size(quick: bool) -> tuple[int, int]:
    """(bytes per array, last-level cache bytes): 4 × the LLC, at least 1 GiB, at most 4 GiB (1 GiB quick)."""
    llc = last_level_cache_bytes()
    if quick:
        return MIN_COPY_BYTES, llc
    return int(min(max(4 * llc, MIN_COPY_BYTES), MAX_COPY_BYTES)), llc


def measure_bandwidth(quick: bool, info: dict) -> float:
    """Copy bandwidth (read + written bytes/s) into ``info``; returns the larger of the two copies."""
    copy_bytes, llc = copy_size(quick)
    repeats = COPY_REPEATS_QUICK if quick else COPY_REPEATS
    bw = copy_bandwidth(copy_bytes, repeats)
    info["copy_bytes"], info["llc"], info["bw"], info["copy_repeats"] = copy_bytes, llc, bw, repeats
    bandwidth = max(bw.values())
    print(f"copy bandwidth, bytes read + written per second ({copy_bytes / 2**20:.0f} MiB arrays, best of "
          f"{repeats}): " + ", ".join(f"{k} {v / 1e9:.1f} GB/s" for k, v in bw.items())
          + f" -> floor {bandwidth / 112:.3g} node-steps/s (float64, 112 B/node-step), "
          f"{bandwidth / 56:.3g} (float32, 56 B)", flush=True)
    return bandwidth


def run(quick: bool) -> dict:
    sizes = (512, 1024)
    energies = ("neo-hookean", "linear")
    dtypes = (np.float64, np.float32)
    cpu_repeats = 3 if quick else 7
    info = {
        "g_delta": params("neo-hookean").g_delta,
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "threads": numba.get_num_threads(),
        "date": _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z"),
        "versions": (f"Python {platform.python_version()}, NumPy {np.__version__}, Numba {numba.__version__}, "
                     f"llvmlite {__import__('llvmlite').__version__}"),
        "load": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "quick": quick,
    }
    bandwidth = measure_bandwidth(quick, info)

    rows = []
    for energy in energies:
        p = params(energy)
        for dtype in dtypes:
            # compile (and warm) both steppers on a small grid first: tracing and timing exclude it
            g16, s16, d16, b16 = realistic_state(16, dtype)
            CpuStepper(p, g16, DT, b16, d16).step(s16.copy(), 2)
            ReferenceStepper(p, g16, DT, b16, d16).step(s16.copy(), 1)
        for n in sizes:
            for dtype in dtypes:
                grid, s0, damping, bcs = realistic_state(n, dtype)
                nodes = grid.nodes
                res = {"energy": energy, "n": n, "dtype": np.dtype(dtype).name}
                # cpu
                mk_cpu = lambda: CpuStepper(p, grid, DT, bcs, damping)  # noqa: E731
                s = s0.copy()
                res["cpu_bpn"] = peak_bytes(mk_cpu, s, 2) / nodes
                cpu = mk_cpu()
                cpu.step(s, CPU_STEPS)  # warm-up
                res["cpu"] = nodes / time_stepper(cpu, s, CPU_STEPS, cpu_repeats)
                # the same on one thread (per-core efficiency; less sensitive to a busy machine)
                threads = numba.get_num_threads()
                numba.set_num_threads(1)
                try:
                    cpu1 = mk_cpu()
                    cpu1.step(s, 2)
                    res["cpu1"] = nodes / time_stepper(cpu1, s, CPU_STEPS, cpu_repeats)
                    res["intact"] = cpu1.intact_rows_taken / (grid.ny - 2)
                    if dtype == np.float64:
                        # every row evaluated in full (no intact-row constants): what the path saves, and
                        # the rate to hold against the in-cache one below
                        full = CpuStepper(p, grid, DT, bcs, damping, intact_rows=False)
                        sf = s0.copy()
                        full.step(sf, 2)
                        res["cpu1_full"] = nodes / time_stepper(full, sf, CPU_STEPS, cpu_repeats)
                finally:
                    numba.set_num_threads(threads)
                # reference
                mk_ref = lambda: ReferenceStepper(p, grid, DT, bcs, damping)  # noqa: E731
                s = s0.copy()
                res["ref_bpn"] = peak_bytes(mk_ref, s, 1) / nodes
                ref = mk_ref()
                ref_repeats = (2 if n >= 1024 else 3) if quick else (3 if n >= 1024 else 5)
                res["ref"] = nodes / time_stepper(ref, s, 1, ref_repeats)
                floor = 14 * np.dtype(dtype).itemsize
                res["floor"] = floor
                res["cpu_frac"] = res["cpu"] * floor / bandwidth
                res["ref_frac"] = res["ref"] * floor / bandwidth
                rows.append(res)
                if n == sizes[-1] and dtype == np.float64:
                    info.setdefault("in_cache", {})[energy] = in_cache_rate(p, cpu_repeats)
                print(f"{energy:11s} {n:4d}² {res['dtype']:7s}  reference {res['ref']:.3e}  cpu {res['cpu']:.3e} "
                      f"(1 thread {res['cpu1']:.3e}) node-steps/s  ({res['cpu_frac']:.0%} of floor, "
                      f"×{res['cpu'] / res['ref']:.0f}; {res['cpu_bpn']:.0f} B/node)", flush=True)
    info["load_end"] = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {"info": info, "rows": rows, "bandwidth": bandwidth}


# --- report -----------------------------------------------------------------------

def markdown(result: dict) -> str:
    info, rows, bw = result["info"], result["rows"], result["bandwidth"]
    load = info["load"]
    lines = [
        BEGIN,
        "## Step throughput (`benchmarks/step_throughput.py`" + (" --quick" if info["quick"] else "") + ")",
        "",
        f"- machine: {info['cpu']}, {info['cores']} cores, Numba threads: {info['threads']} "
        f"(layer: {numba.threading_layer()})",
        f"- date: {info['date']}; {info['versions']}",
        f"- load average at start / end: "
        + (f"{load[0]:.2f} / {info['load_end'][0]:.2f}" if load else "n/a")
        + " (a shared machine: compare ratios within this table)",
        f"- copy bandwidth, counted as bytes read + bytes written per second (2 × array size per copy; "
        f"two {info['copy_bytes'] / 2**20:.0f} MiB float64 arrays, last-level cache {info['llc'] / 2**20:.0f} MiB, "
        f"first touched in a `prange` loop with the copy's partition, best of {info['copy_repeats']}): "
        + ", ".join(f"{k} {v / 1e9:.1f} GB/s" for k, v in info["bw"].items())
        + f"; **{bw / 1e9:.1f} GB/s** used for the floor",
        f"- floor: 14 × itemsize bytes read + written per node-step (7 fields read and written once): "
        f"112 B (float64), 56 B (float32) → bandwidth / bytes = {bw / 112:.2e} resp. {bw / 56:.2e} node-steps/s",
        f"- cpu timed as `step(state, {CPU_STEPS})`, best of several calls (also on 1 Numba thread); "
        "reference: best single step",
        f"- physics: {PHYSICS} (g_δ = {info['g_delta']:g}); state: {STATE}",
        "",
        f"| energy | nodes | dtype | reference node-steps/s | cpu node-steps/s ({info['threads']} threads) "
        "| cpu / reference | cpu % of floor | reference % of floor | cpu, 1 thread | intact rows "
        "| cpu, 1 thread, every row in full | cpu B/node | reference B/node |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        full = f"{r['cpu1_full']:.3g} (path ×{r['cpu1'] / r['cpu1_full']:.2f})" if "cpu1_full" in r else "–"
        lines.append(
            f"| {r['energy']} | {r['n']}² | {r['dtype']} | {r['ref']:.3g} | {r['cpu']:.3g} | "
            f"{r['cpu'] / r['ref']:.0f}× | {100 * r['cpu_frac']:.0f} % | {100 * r['ref_frac']:.1f} % | "
            f"{r['cpu1']:.3g} | {100 * r['intact']:.0f} % | {full} | {r['cpu_bpn']:.0f} | {r['ref_bpn']:.0f} |")
    lines += [
        "",
        "intact rows: the share of interior node rows whose φ update took the φ = 1 constants in the last "
        "timed step (`CpuStepper.intact_rows_taken`; the same bits as evaluating them in full). "
        "B/node: state + the stepper's spare buffers, scratch and temporaries (peak, traced with tracemalloc) "
        "per node; target ≤ 150 B/node in float64.",
    ]
    for energy, rates in info.get("in_cache", {}).items():
        fast, slow = rates
        lines.append(
            f"- in cache ({energy}, float64, 1 thread, every row in full, rows of {IN_CACHE_NX} nodes): "
            f"{fast:.3g} node-steps/s on {IN_CACHE_NY[0]} rows (in L2) against {slow:.3g} on {IN_CACHE_NY[1]} rows, "
            f"×{fast / slow:.2f} (the same arithmetic and per-row work; what differs is where the rows come from)")
    lines.append(END)
    return "\n".join(lines) + "\n"


def write_results(text: str, path: Path = RESULTS) -> None:
    write_section(text, BEGIN, END, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, 1 GiB bandwidth arrays")
    ap.add_argument("--no-write", action="store_true", help=f"do not update {RESULTS.name}")
    ap.add_argument("--threads", type=int, default=None, help="Numba threads (default: Numba's)")
    ap.add_argument("--bandwidth-only", action="store_true",
                    help="measure the copy bandwidth and the floor only (prints; never writes)")
    args = ap.parse_args(argv)
    if args.threads:
        numba.set_num_threads(args.threads)
    if args.bandwidth_only:
        info = {"load": os.getloadavg() if hasattr(os, "getloadavg") else None}
        print(f"Numba threads: {numba.get_num_threads()}; load average {info['load'][0]:.2f}")
        measure_bandwidth(args.quick, info)
        print(f"threading layer: {numba.threading_layer()}; load average at end {os.getloadavg()[0]:.2f}")
        return 0
    result = run(args.quick)
    text = markdown(result)
    print()
    print(text)
    if not args.no_write:
        write_results(text)
        print(f"updated {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
