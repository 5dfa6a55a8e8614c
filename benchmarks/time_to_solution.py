"""Time to solution: wall seconds per simulated ξ/c_s of the default time stepping against the paper's.

    python benchmarks/time_to_solution.py [--quick] [--no-write] [--threads N] [--full-relax]

Compares, in one run, two time-stepping schemes of the ``cpu`` backend:

* **default**: ``time.dt = "auto"``, ``time.phi_substeps = "auto"`` (what ``load_config`` gives
  when the [time] section is left out: Δt near the mechanical stability limit, the φ update
  split into the sub-steps that lift the phase-field diffusion limit);
* **paper**: ``time.dt = 8e-4``, ``time.phi_substeps = 1`` (the paper's Δt, one φ update per step);

on two geometries, each at g_δ = 10⁻² (the default) and g_δ = 10⁻³ (``model.g_delta = 0.001``):

* **strip**: the default strip, ``load_config(None)`` (H = 40ξ, W = 80ξ, neo-Hookean, KKL);
* **box**: W = H = 200ξ, ℓ = 0 (``grid.height = 200``, ``grid.width = 200``,
  ``model.energy = linear``, ``model.degradation = modified``, ``loading.w_over_gamma0 = 1.16``).

How it times. The run's own objects are built as ``dynfrac.simulation.Simulation`` builds them
(``build_setup``, ``setup.initial_state``, the tip, ``setup.damping_profile``, ``make_stepper`` with
the resolved Δt and φ sub-steps), on the real initial state with its crack: the φ sub-steps cost
extra work only on the rows where φ < 1, so an intact state would flatter the default scheme.
The start-up (setup + static relaxation + tip) is timed once per geometry and reported
separately: it does not depend on Δt nor on g_δ (the statics see neither), so all four runs of a
geometry start from copies of the same state. Each stepper is warmed up first (``step(state, 3)``
on a copy: Numba compilation excluded; the warm-up time is reported). Then the two schemes of a
case are timed interleaved, ``step(state, n)`` with n = ``output.timeseries_every`` steps per call
as in the run loop (fewer in --quick), turn about, until each has at least the target wall time
(10 s; 1.5 s / 3 s with --quick), so that load from other processes hits both alike. A scheme's
state is restarted from the initial state (copy not timed) when it reaches the simulated window
of 4 ξ/c_s, so every case times the same early stretch of the run (the crack at its initial
length; a run whose crack has branched has a wider φ < 1 band and more sub-stepping work).
Per-tick diagnostics, output and the treadmill of a real run are not timed.

Reported per case: Δt, φ sub-steps, the stability limit that binds (``cfg.stability_limits()``),
wall s/step, node-steps/s, wall s per ξ/c_s (= wall per step / Δt) and the time-to-solution ratio
against Δt = 8e-4 (wall per ξ/c_s of the paper scheme / that of the row). The last line reads
``time-to-solution: <N>x over dt = 8e-4 (...)``, N the ratio on the default strip at g_δ = 10⁻²,
the other cases in the parentheses.

Threads: ``--threads N`` (0 = all of Numba's); by default 1 when the 1-minute load average at start
is ≥ 0.5 (other jobs running: Numba's OpenMP layer spin-waits under oversubscription), else all.

The box's initial state needs the static relaxation: with the Newton–Krylov start it takes ≈ 1 min at
1001 × 1001 nodes, so ``BOX_RELAX_MAX_ITER`` is None (the configured relaxation); an integer caps the
Newton iterations (the throughput barely depends on the relaxation's last digits), ``--full-relax``
ignores the cap.

Writes a section between markers into ``benchmarks/RESULTS.md`` (appended the first time,
replaced on later runs); ``--no-write``: print only.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import math
import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from dynfrac.diagnostics.tip import locate_tip
from dynfrac.io import load_config
from dynfrac.kernels import make_stepper
from dynfrac.simulation import Simulation

from results_file import RESULTS, write_section  # noqa: E402  (benchmarks/ is the script's own directory)
BEGIN, END = "<!-- time_to_solution:begin -->", "<!-- time_to_solution:end -->"

#: Newton iterations of the box's static relaxation (None: the configured ``setup.relax_max_iter``)
BOX_RELAX_MAX_ITER: int | None = None  # the Newton–Krylov start relaxes 1001² in ~1 min

PAPER_DT = 8e-4
PAPER = (f"time.dt={PAPER_DT!r}", "time.phi_substeps=1")
DEFAULT = ()  # the [time] defaults: dt = "auto", phi_substeps = "auto"
SCHEMES = (("default", DEFAULT), ("paper", PAPER))
G_DELTAS = (1e-2, 1e-3)
GEOMETRIES = {
    "strip": (),
    "box": ("grid.height=200", "grid.width=200", "model.energy=linear", "model.degradation=modified",
            "loading.w_over_gamma0=1.16"),
}
WINDOW = 4.0  # ξ/c_s: simulated stretch timed from the initial state (restarted when reached)
TARGET_S = {False: {"strip": 10.0, "box": 10.0}, True: {"strip": 1.5, "box": 3.0}}  # wall per scheme
QUICK_CHUNK = 20  # steps per call with --quick (else output.timeseries_every)
WARMUP_STEPS = 3


def _quiet(_msg: str) -> None:
    pass


# --- building the run's objects ------------------------------------------------------

def overrides(geometry: str, g_delta: float, scheme: tuple[str, ...], full_relax: bool, threads: int) -> list[str]:
    ov = (list(GEOMETRIES[geometry]) + ["run.backend=cpu", f"model.g_delta={g_delta!r}", f"run.threads={threads}"]
          + list(scheme))  # the backend timed is the configuration's (make_run reads sim.backend)
    if geometry == "box" and BOX_RELAX_MAX_ITER is not None and not full_relax:
        ov.append(f"setup.relax_max_iter={BOX_RELAX_MAX_ITER}")
    return ov


def binding_limit(cfg) -> tuple[str, float]:
    """(the limit that binds, Δt / that limit) as the run reports them (``Config.time_step_report``:
    the strained limits, diffusion of Δt/phi_substeps)."""
    rep = cfg.time_step_report()
    return rep["binding"], rep["fraction_of_limit"]


@dataclass
class Start:
    """A geometry's initial state (shared by its four runs) and its start-up time."""

    state: object
    x0: float
    x_tip: float
    seconds: float
    relax: dict
    grid: object
    describe: dict


def start_up(cfg, dtype) -> Start:
    t0 = time.perf_counter()
    sim = Simulation(cfg, None, log=_quiet)
    state, rep = sim.setup.initial_state(dtype, log=_quiet)
    x0 = float(state.extra.get("x0", 0.0))
    tip = locate_tip(state.phi, sim.grid.spacing, x0, sim.setup.y0)
    seconds = time.perf_counter() - t0
    return Start(state, x0, float(tip.x), seconds, rep.as_dict(), sim.grid, sim.setup.describe())


@dataclass
class Run:
    """One (case, scheme): its stepper, its current state and the time spent stepping it."""

    name: str
    cfg: object
    dt: float
    k: int
    binding: str
    dt_over_limit: float
    nodes: int
    stepper: object
    start: Start
    state: object = None
    wall: float = 0.0
    steps: int = 0
    calls: int = 0
    restarts: int = 0
    warmup: float = 0.0
    best_call: float = math.inf  # best wall per step of one call
    window_steps: int = 0

    def fresh(self) -> None:
        self.state = self.start.state.copy()

    def advance(self, n: int) -> None:
        if self.state is None or self.state.step >= self.window_steps:
            if self.state is not None:
                self.restarts += 1
            self.fresh()
        n = min(n, self.window_steps - self.state.step)
        t = time.perf_counter()
        with np.errstate(all="ignore"):
            self.stepper.step(self.state, n)
        w = time.perf_counter() - t
        self.wall += w
        self.steps += n
        self.calls += 1
        self.best_call = min(self.best_call, w / n)

    # derived
    @property
    def s_per_step(self) -> float:
        return self.wall / self.steps

    @property
    def node_steps(self) -> float:
        return self.nodes / self.s_per_step

    @property
    def s_per_time(self) -> float:
        return self.s_per_step / self.dt

    @property
    def sim_time(self) -> float:
        return self.steps * self.dt


def make_run(name: str, cfg, start: Start) -> Run:
    sim = Simulation(cfg, None, log=_quiet)
    if sim.grid != start.grid:
        raise RuntimeError(f"{name}: grid {sim.grid} differs from the start-up grid {start.grid}")
    dt = float(sim.dt)
    k = int(cfg.time.phi_substeps)
    damping = sim.setup.damping_profile(start.x0, start.x_tip)
    # as Simulation._run builds it (the configuration's validation checked Δt, with the grips' strain)
    stepper = make_stepper(sim.backend, sim.params, sim.grid, dt, sim.setup.boundaries, damping,
                           phi_substeps=k, check_stability=False)
    binding, frac = binding_limit(cfg)
    run = Run(name, cfg, dt, k, binding, frac, sim.grid.nodes, stepper, start,
              window_steps=max(1, int(round(WINDOW / dt))))
    warm = start.state.copy()
    t = time.perf_counter()
    with np.errstate(all="ignore"):
        stepper.step(warm, WARMUP_STEPS)
    run.warmup = time.perf_counter() - t
    if not warm.is_finite():
        raise RuntimeError(f"{name}: non-finite state after the warm-up steps")
    return run


def time_interleaved(runs: list[Run], chunk: int, target: float) -> None:
    """Turn about, ``chunk`` steps each, until every run has ``target`` seconds of stepping."""
    while any(r.wall < target for r in runs):
        for r in runs:
            r.advance(chunk)
    for r in runs:
        if not r.state.is_finite():
            raise RuntimeError(f"{r.name}: non-finite state after timing")


# --- the benchmark ---------------------------------------------------------------------

def _log(msg: str) -> None:
    print(msg, flush=True)


def run(quick: bool, threads: int, full_relax: bool, log=_log) -> dict:
    dtype = np.float64
    info = {
        "cpu": _cpu_model(), "cores": os.cpu_count(), "threads": numba.get_num_threads(),
        "layer": None, "quick": quick, "full_relax": full_relax,
        "date": _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z"),
        "versions": (f"Python {platform.python_version()}, NumPy {np.__version__}, Numba {numba.__version__}"),
        "load": os.getloadavg() if hasattr(os, "getloadavg") else None,
    }
    t_all = time.perf_counter()
    cases = []
    for geometry in GEOMETRIES:
        base = load_config(None, overrides(geometry, G_DELTAS[0], DEFAULT, full_relax, threads))
        start = start_up(base, dtype)
        rel = start.relax
        log(f"{geometry}: {start.grid.ny} × {start.grid.nx} nodes; start-up (setup + relaxation + tip) "
            f"{start.seconds:.1f} s, relaxation {'converged' if rel.get('converged') else 'NOT converged'} in "
            f"{rel.get('iterations')} iterations (residual {rel.get('residual', float('nan')):.2e})")
        info.setdefault("startup", {})[geometry] = start.seconds
        for g_delta in G_DELTAS:
            runs = []
            for name, scheme in SCHEMES:
                cfg = load_config(None, overrides(geometry, g_delta, scheme, full_relax, threads))
                runs.append(make_run(name, cfg, start))
            chunk = QUICK_CHUNK if quick else base.output.timeseries_every
            time_interleaved(runs, chunk, TARGET_S[quick][geometry])
            paper = next(r for r in runs if r.name == "paper")
            if paper.dt != PAPER_DT or paper.k != 1:
                raise RuntimeError(f"paper scheme resolved to dt = {paper.dt}, phi_substeps = {paper.k}")
            case = {"geometry": geometry, "g_delta": g_delta, "start": start, "runs": runs, "chunk": chunk,
                    "ratio": {r.name: paper.s_per_time / r.s_per_time for r in runs}}
            cases.append(case)
            log(f"  g_δ = {g_delta:g}: " + "; ".join(
                f"{r.name} dt = {r.dt:.4g}, k = {r.k}: {r.s_per_step * 1e3:.3f} ms/step, "
                f"{r.s_per_time:.3g} s per ξ/c_s ({r.steps} steps, {r.wall:.1f} s)" for r in runs)
                + f" -> {case['ratio']['default']:.2f}x")
    info["layer"] = numba.threading_layer()
    info["total_s"] = time.perf_counter() - t_all
    info["load_end"] = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {"info": info, "cases": cases}


def _cpu_model() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


# --- report --------------------------------------------------------------------------

def geometry_text(cfg, start: Start) -> str:
    g = cfg.grid
    return (f"H = {g.height:g}ξ, W = {g.width:g}ξ, Δ = {g.spacing:g}ξ ({start.grid.ny} × {start.grid.nx} = "
            f"{start.grid.nodes:,} nodes), {cfg.model.energy}, {cfg.model.degradation}, "
            f"𝒲/Γ0 = {cfg.loading.w_over_gamma0:g}")


def summary_line(cases: list[dict]) -> str:
    def key(c):
        return f"{c['geometry']} g_delta={c['g_delta']:g}"

    main = next(c for c in cases if c["geometry"] == "strip" and c["g_delta"] == G_DELTAS[0])
    others = "; ".join(f"{key(c)}: {c['ratio']['default']:.1f}x" for c in cases if c is not main)
    return f"time-to-solution: {main['ratio']['default']:.1f}x over dt = 8e-4 ({others})"


def tables(result: dict) -> list[str]:
    info, cases = result["info"], result["cases"]
    lines = []
    seen = set()
    for c in cases:
        start, runs = c["start"], c["runs"]
        cfg = runs[0].cfg
        if c["geometry"] not in seen:
            seen.add(c["geometry"])
            rel = start.relax
            state = "converged" if rel.get("converged") else "not converged"
            relax_note = ""
            if c["geometry"] == "box" and BOX_RELAX_MAX_ITER is not None and not info["full_relax"]:
                relax_note = f" (relaxation capped at {BOX_RELAX_MAX_ITER} Newton iteration(s): BOX_RELAX_MAX_ITER)"
            lines += ["", f"### {c['geometry']}: {geometry_text(cfg, start)}", "",
                      f"start-up (setup + static relaxation + tip, once; the same for every Δt and g_δ): "
                      f"**{start.seconds:.1f} s**, relaxation {state} in {rel.get('iterations')} iteration(s), "
                      f"residual {rel.get('residual', float('nan')):.1e}" + relax_note]
        lines += [
            "",
            f"g_δ = {c['g_delta']:g} ({c['chunk']} steps per call, interleaved; warm-up, i.e. compilation: "
            + ", ".join(f"{r.name} {r.warmup:.1f} s" for r in runs) + ")",
            "",
            "| scheme | dt (ξ/c_s) | φ substeps | limit that binds (dt / limit) | wall s/step | node-steps/s "
            "| wall s per ξ/c_s | vs dt = 8e-4 | steps timed (ξ/c_s) |",
            "|---|---:|---:|---|---:|---:|---:|---:|---:|",
        ]
        for r in runs:
            lines.append(
                f"| {r.name} | {r.dt:.4g} | {r.k} | {r.binding.replace('_', '-')} ({r.dt_over_limit:.2f}) | "
                f"{r.s_per_step:.3e} | {r.node_steps:.3g} | {r.s_per_time:.3g} | {c['ratio'][r.name]:.2f}× | "
                f"{r.steps} ({r.sim_time:.3g}) |")
    return lines


def markdown(result: dict) -> str:
    info = result["info"]
    load = info["load"]
    head = [
        BEGIN,
        "## Time to solution (`benchmarks/time_to_solution.py`" + (" --quick" if info["quick"] else "") + ")",
        "",
        f"- machine: {info['cpu']}, {info['cores']} cores, Numba threads: {info['threads']} "
        f"(layer: {info['layer']}); backend cpu, float64",
        f"- date: {info['date']}; {info['versions']}",
        "- load average at start / end: " + (f"{load[0]:.2f} / {info['load_end'][0]:.2f}" if load else "n/a")
        + " (a shared machine: compare the ratios, measured interleaved within one case)",
        "- default = `time.dt = \"auto\"`, `time.phi_substeps = \"auto\"`; paper = `time.dt = 8e-4`, "
        "`time.phi_substeps = 1`; wall s per ξ/c_s = wall s/step ÷ Δt; vs dt = 8e-4 = the paper scheme's "
        "wall per ξ/c_s over the row's (the time-to-solution speed-up)",
        f"- stepping only (`stepper.step`), from the relaxed initial state with its crack, restarted every "
        f"{WINDOW:g} ξ/c_s; compile time and start-up excluded (reported apart); no per-tick diagnostics or output",
    ]
    return "\n".join(head + tables(result) + ["", "`" + summary_line(result["cases"]) + "`", END]) + "\n"


def write_results(text: str, path: Path = RESULTS) -> None:
    write_section(text, BEGIN, END, path)


def default_threads() -> tuple[int, str]:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0
    if load >= 0.5:
        return 1, f"1 (load average {load:.2f} at start: other jobs are running)"
    return 0, f"all ({numba.get_num_threads()}; load average {load:.2f} at start)"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="short timing windows (under 5 minutes)")
    ap.add_argument("--no-write", action="store_true", help=f"do not update {RESULTS.name}")
    ap.add_argument("--threads", type=int, default=None,
                    help="Numba threads (0 = all); default 1 if the load average is ≥ 0.5, else all")
    ap.add_argument("--full-relax", action="store_true",
                    help="relax the box's initial state fully (default: BOX_RELAX_MAX_ITER Newton iterations)")
    args = ap.parse_args(argv)
    if args.threads is None:
        threads, why = default_threads()
    else:
        threads, why = args.threads, f"{args.threads or 'all'} (--threads)"
    if threads:
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    print(f"Numba threads: {why}", flush=True)
    result = run(args.quick, threads, args.full_relax)
    text = markdown(result)
    print()
    print(text.replace(BEGIN + "\n", "").replace(END + "\n", ""))
    if not args.no_write:
        write_results(text)
        print(f"updated {RESULTS}")
    print(summary_line(result["cases"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
