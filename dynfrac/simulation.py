"""The run loop: steps in ticks on the backend, diagnostics, output and
checkpoints between ticks, stopping rules, progress.

A tick is ``output.timeseries_every`` steps. After each tick the loop
locates the tip, applies the treadmill and the damping profile, appends a
row to ``timeseries.csv``, writes field snapshots and checkpoints on their
schedules, and checks the stopping rules. Everything between ticks is a
deterministic function of the state, so a run resumed from any checkpoint
reproduces the uninterrupted run bit for bit.

Usage::

    from dynfrac import Simulation, load_config
    sim = Simulation(load_config("my.toml"), "runs/my")
    summary = sim.run()            # or Simulation(..., resume=True).run()
"""
from __future__ import annotations

import copy
import csv
import math
import os
import signal
import sys
import time as _time
import warnings
from pathlib import Path

import numpy as np

from . import __version__
from .diagnostics.branches import snapshot_split
from .diagnostics.tip import (TRANSIENT_TIME, VELOCITY_WINDOW, format_event, locate_tip,  # noqa: F401
                             smoothed_velocity, track_tip)
from .io import (
    CheckpointWarning,
    FieldWriter,
    OutputError,
    RunDirectory,
    TimeseriesWriter,
    atomic_write_bytes,
    config_hash,
    load_latest_checkpoint,
    save_checkpoint,
    truncate_timeseries,
)
from .io.atomic import TMP_SUFFIX
from .io.rundir import RunDirRefused
from .kernels import Clock, check_backend, make_stepper
from .kernels.observe import observed_energies
from .setups import build_setup
from .setups.relax import check_converged
from .setups.kick import Kick

SPLIT_CHECK_INTERVAL = 1.0  # ξ/c_s between tip-split checks of run.stop_after_split
RUNAWAY_SPEED = 50.0  # c_s: |v| above this anywhere is a runaway state
TIMESERIES_COLUMNS = ["step", "t", "x_tip", "y_tip", "v", "d_over_H", "x_offset", "T", "U", "U_strain",
                      "dissipated", "E_total", "max_speed", "min_phi", "damped", "treadmill", "E_balance"]


class RunStopped(Exception):
    """The run ended abnormally (non-finite state, runaway); ``status`` says how."""

    def __init__(self, status: str, message: str):
        super().__init__(message)
        self.status = status


class _Signals:
    """Defer SIGINT/SIGTERM to the next tick boundary so the state is never half-updated."""

    def __init__(self):
        self.received: int | None = None
        self._old = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread
                pass
        return self

    def _handle(self, signum, frame):
        if self.received is not None:  # second signal: give up at once
            raise KeyboardInterrupt
        self.received = signum

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)


#: the environment variable of the reliability tests' fault injection (``dynfrac.testing.faults.FAULT_ENV``):
#: when it is set and non-empty, ``Simulation.run`` imports that test module and lets it add its hooks
FAULT_ENV = "DYNFRAC_FAULT"


class RunHooks:
    """Observers called by the run loop at fixed points; empty in production (each call is a loop over
    nothing). A hook is any object with some of these methods (each one optional):

      before_checkpoint(sim, state)  a checkpoint is about to be written (run directory only)
      after_step(sim, state)         a tick's steps are done, before the state is checked or observed
      before_row(sim, row)           a tick's time-series row is about to be appended (run directory only)
      on_end(sim)                    ``run()`` is over (also when it raised)

    Hooks must not change the physics of a healthy run; the one user is test machinery
    (``dynfrac.testing.faults``, armed by ``$DYNFRAC_FAULT``).
    """

    def __init__(self, hooks=()):
        self._hooks = list(hooks)

    def add(self, hook) -> None:
        self._hooks.append(hook)

    def remove(self, hook) -> None:
        self._hooks.remove(hook)

    def __len__(self) -> int:
        return len(self._hooks)

    def __iter__(self):
        return iter(list(self._hooks))

    def call(self, point: str, *args) -> None:
        """Call ``point(*args)`` on every hook that has it, in the order they were added."""
        for hook in self._hooks:
            fn = getattr(hook, point, None)
            if fn is not None:
                fn(*args)


class Simulation:
    """One run of a validated configuration into a run directory.

    Args:
      config: a ``dynfrac.io.Config``.
      out: run directory (created after validation; None = no output at all,
        for use from Python: the state stays in ``self.state``).
      resume: continue from the newest good checkpoint in ``out``.
      force: resume even if the configuration's hash differs.
      before_create: called with no arguments after every check passed, just before the run directory is
        created or reopened (``dynfrac run --force`` moves the old run aside there).
      log: callable for one-line messages (default: print to stderr).

    The backend is the configuration's ``run.backend`` and nothing else (so config.toml says what ran):
    to choose one, set it in the configuration (``load_config(..., ["run.backend=reference"])``,
    ``Config.with_overrides``, ``dynfrac run --set run.backend=...`` or ``--backend``).

    Attributes: ``clock`` (the run's :class:`dynfrac.kernels.Clock`, t = step · Δt), ``state`` (after
    ``run()``), ``hooks`` (:class:`RunHooks`, empty unless a test adds some).
    """

    def __init__(self, config, out: str | Path | None = None, *, resume: bool = False,
                 force: bool = False, log=None, command_line=None, before_create=None):
        self.cfg = config
        self.log = log or (lambda m: print(m, file=sys.stderr, flush=True))
        self.backend = config.run.backend
        self.params = config.model_params()
        self.setup = build_setup(config)
        self.kick = Kick.from_config(config)  # one-off lateral tip kick (None: none)
        self.grid = self.setup.grid
        self.clock = Clock(config.time.dt)  # the run's one clock: t = step · Δt
        rep = config.time_step_report()
        self._binding = (f"{rep['fraction_of_mechanical']:.2g}× {rep['chosen_by'].replace('_', '-')} limit")
        self.dtype = np.dtype(config.run.dtype)
        self.every = config.output.timeseries_every
        self.resume, self.force = resume, force
        check_backend(self.backend)
        if out is not None and before_create is not None:
            before_create()  # every other check passed (the CLI moves an old run aside here)
        if out is not None and not resume and RunDirectory(out).checkpoint_steps():  # checked before any write
            raise RunDirRefused(out, "holds checkpoints of an earlier run; use --resume to continue, --force to "
                                     "start over (dynfrac run), or choose a new run directory")
        self.rundir = RunDirectory.create(out, config, command_line, force=force) if out is not None else None
        self.hash = config_hash(config)
        # setup-specific time-series columns (e.g. the J-integral of the centred crack)
        self.columns = TIMESERIES_COLUMNS + list(self.setup.extra_columns)
        if config.run.threads:
            import numba

            numba.set_num_threads(min(config.run.threads, numba.config.NUMBA_NUM_THREADS))
        self.state = None
        self._eta = None  # the damping profile (nx,) the last steps ran with
        self.relax_report = None
        self.startup = None  # relaxation wall time and peak memory, when this session relaxed
        self.status = "running"
        self.hooks = RunHooks()  # observers at fixed points of the loop (none in production; see RunHooks)

    @property
    def dt(self) -> float:
        """Δt (ξ/c_s): ``self.clock.dt``."""
        return self.clock.dt

    # ------------------------------------------------------------------ state
    def _initial(self):
        """Relaxed initial state (or the newest good checkpoint when resuming)."""
        if self.rundir is not None and (self.resume or any(self.rundir.checkpoints.glob("ckpt_*.npz"))):
            if not self.resume:
                raise FileExistsError(f"{self.rundir.path}: holds checkpoints of an earlier run; "
                                      "use --resume to continue it or choose a new --out")
            with warnings.catch_warnings(record=True) as skipped:  # one line each through self.log instead
                warnings.simplefilter("always", CheckpointWarning)
                loaded = load_latest_checkpoint(self.rundir.checkpoints, expected_config=self.cfg, force=self.force)
            logged = []
            for w in skipped:  # the damaged files: reported even when none of the checkpoints is usable
                if issubclass(w.category, CheckpointWarning):
                    logged.append(str(w.message))
                    self.log(f"checkpoint: {w.message}")
                else:
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            if loaded is not None:
                for msg in loaded.report:
                    if msg not in logged:
                        self.log(f"checkpoint: {msg}")
                self.log(f"resuming from {loaded.path.name} (step {loaded.state.step})")
                self.relax_report = loaded.meta.get("relaxation")
                return loaded.state, True
            self.log("no usable checkpoint: starting from the beginning")
        t0 = _time.perf_counter()
        state, rep = self.setup.initial_state(self.dtype, log=self.log)
        self.relax_report = rep.as_dict()
        # start-up cost (kept out of the relaxation report, which resume compares bit for bit)
        self.startup = {"relax_wall_s": getattr(rep, "wall_s", None),
                        "relax_peak_rss_bytes": getattr(rep, "peak_rss_bytes", None),
                        "relax_solver": getattr(rep, "solver", None)}
        self.log(f"relaxation: {'converged' if rep.converged else 'NOT converged'} in {rep.iterations} Newton "
                 f"iterations to residual {rep.residual:.2e} ({_time.perf_counter() - t0:.1f} s)")
        x0 = float(state.extra.get("x0", 0.0))  # the setup chooses its frame: x of column 0
        check_converged(rep, self.setup.relax_tol, self.setup.relax_max_iter)  # no run from a non-equilibrium start
        tip = locate_tip(state.phi, self.grid.spacing, x0, self.setup.y0, anchor=self.setup.crack_anchor)
        state.extra.update({"x0": x0, "x_tip0": tip.x, "events": [], "tip_t": [0.0], "tip_x": [tip.x], "x_tip": tip.x,
                            "y_tip": tip.y, "v": float("nan"), "v_max": 0.0, "wall": 0.0})
        return state, False

    def _checkpoint(self, state):
        if self.rundir is None:
            return
        self.hooks.call("before_checkpoint", self, state)
        save_checkpoint(self.rundir.checkpoints, state, {"relaxation": self.relax_report},
                        keep=self.cfg.output.keep_checkpoints, config=self.cfg)

    # ------------------------------------------------------------------ diagnostics
    def _observe(self, state) -> dict:
        ex = state.extra
        h = self.grid.spacing
        t = self.clock.now(state)
        # the crack's own front (damage not connected to it is an event), with the jump guard
        prev = {"t": ex["tip_t"][-1], "x": ex["x_tip"], "y": ex["y_tip"]} if ex.get("tip_t") else None
        tip, new_events = track_tip(state.phi, h, ex["x0"], self.setup.y0, t, prev, ex.setdefault("events", []),
                                    anchor=self.setup.crack_anchor, c_max=self.params.c_d)
        for ev in new_events:
            self.log(format_event(ev))
        tt = ex["tip_t"] + [t]
        xx = ex["tip_x"] + [tip.x]
        keep = [k for k, ti in enumerate(tt) if ti >= t - VELOCITY_WINDOW - 1e-9]
        keep = list(range(max(0, len(tt) - 3), len(tt))) if len(keep) < 3 else keep
        ex["tip_t"] = [tt[k] for k in keep]
        ex["tip_x"] = [xx[k] for k in keep]
        # a speed only once the window is full (the tip history starts at t = 0): NaN before, a blank in the CSV
        v = (smoothed_velocity(np.array(ex["tip_t"]), np.array(ex["tip_x"]), VELOCITY_WINDOW)
             if t >= VELOCITY_WINDOW - 1e-9 else float("nan"))
        ex["x_tip"], ex["y_tip"], ex["v"] = tip.x, tip.y, v
        if np.isfinite(v) and t > TRANSIENT_TIME:  # skip the initial relaxation of the φ profile
            ex["v_max"] = max(ex.get("v_max", 0.0), v)
        # the energies and the budget's damping power (operators.discrete_energies, budget.damping_power) in one
        # compiled pass: in NumPy they cost as much as ≈ 40 steps per row
        en = observed_energies(state, self.params, self.grid, self._eta)
        p_damp = en["p_damp"]  # integrated by the trapezoid rule
        t_prev = ex.get("t_obs", t)
        ex["damped"] = ex.get("damped", 0.0) - 0.5 * (ex.get("p_damp", p_damp) + p_damp) * (t - t_prev)
        ex["p_damp"], ex["t_obs"] = p_damp, t
        ex.setdefault("treadmill", 0.0)
        speed = en["max_speed"]
        row = {"step": state.step, "t": t, "x_tip": tip.x, "y_tip": tip.y, "v": v,
                "d_over_H": (tip.x - ex["x_tip0"]) / self.setup.height, "x_offset": ex["x0"],
                "T": en["T"], "U": en["U"], "U_strain": en["U_strain"], "dissipated": state.dissipated,
                "E_total": en["T"] + en["U"] + state.dissipated, "max_speed": speed,
                "min_phi": float(state.phi.min()), "damped": ex["damped"], "treadmill": ex["treadmill"],
                "E_balance": en["T"] + en["U"] + state.dissipated + ex["damped"] + ex["treadmill"]}
        row.update(self.setup.observe(state, row))  # setup-specific measurements, a pure function of (state, row)
        return row

    def _check_health(self, state, row=None):
        """Raise RunStopped on a non-finite state (``row`` None) or a runaway one (``row`` given)."""
        bad = None
        if row is None:
            for name in ("phi", "ux", "uy", "vx", "vy"):
                a = getattr(state, name)
                if not np.isfinite(a).all():
                    j, i = np.argwhere(~np.isfinite(a))[0]
                    bad = ("non-finite", f"non-finite {name}", j, i)
                    break
        elif row["max_speed"] > RUNAWAY_SPEED:
            sp = state.vx.astype(np.float64) ** 2 + state.vy.astype(np.float64) ** 2
            j, i = np.unravel_index(np.argmax(sp), sp.shape)
            bad = ("runaway", f"|v| = {row['max_speed']:.3g} c_s > {RUNAWAY_SPEED:g} c_s", j, i)
        elif state.phi.min() < -0.5 or state.phi.max() > 1.0 + 1e-6:
            j, i = np.unravel_index(np.argmax(np.abs(state.phi - 0.5)), state.phi.shape)
            bad = ("runaway", f"φ left [0, 1] (min {state.phi.min():.3g}, max {state.phi.max():.3g})", j, i)
        if bad is None:
            return
        status, what, j, i = bad
        x = state.extra["x0"] + i * self.grid.spacing
        y = self.setup.y0 + j * self.grid.spacing
        msg = (f"{what} at step {state.step}, t = {self.clock.now(state):.6g} ξ/c_s, node (j={j}, i={i}) "
               f"x = {x:.4g} ξ, y = {y:.4g} ξ; the last good checkpoint is kept")
        if self.rundir is not None:
            import io

            buf = io.BytesIO()
            np.savez(buf, **state.arrays(), step=state.step, x0=state.extra["x0"])
            try:
                atomic_write_bytes(self.rundir.path / "diagnostic_snapshot.npz", buf.getvalue())
                msg += f"; snapshot in {self.rundir.path / 'diagnostic_snapshot.npz'}"
            except OutputError as exc:  # e.g. disk full: the stop itself must still be reported
                msg += f"; no snapshot ({exc})"
        raise RunStopped(status, msg)

    # ------------------------------------------------------------------ loop
    def run(self) -> dict:
        """Run to a stopping rule (or the end of a resumed run); returns the summary."""
        added = []
        if os.environ.get(FAULT_ENV):  # the reliability tests' fault injection (test machinery, never in production)
            from .testing.faults import install

            added.append(install(self))
        try:
            return self._run()
        finally:
            try:
                self.hooks.call("on_end", self)
            finally:
                for hook in added:
                    self.hooks.remove(hook)

    def _run(self) -> dict:
        cfg = self.cfg
        state, resumed = self._initial()
        self.state = state
        self._eta = self.setup.damping_profile(state.extra["x0"], state.extra["x_tip"])
        if cfg.output.fields_every != "auto" or "fields_every" not in state.extra:
            state.extra["fields_every"] = cfg.fields_interval()  # "auto" is fixed when the run starts
        self.fields_every = float(state.extra["fields_every"])
        ts = fw = None
        if self.rundir is not None:
            for p in self.rundir.path.glob(f".*{TMP_SUFFIX}"):  # left by writes killed before their rename
                p.unlink(missing_ok=True)
            if not resumed:  # outputs of a start killed before its first checkpoint
                import shutil

                self.rundir.timeseries.unlink(missing_ok=True)
                shutil.rmtree(self.rundir.fields, ignore_errors=True)
            if resumed:
                truncate_timeseries(self.rundir.timeseries, state.step)
                self._continue_columns(self.rundir.timeseries)
            ts = TimeseriesWriter(self.rundir.timeseries, self.columns)
            if self.fields_every > 0:
                fw = FieldWriter(self.rundir.fields, self.grid.shape, self.grid.spacing, self.dtype, y0=self.setup.y0,
                                 attrs=self._fields_attrs())
                if resumed:
                    fw.truncate_after(state.step)
                    if fw.count and fw.steps()[-1] == state.step and not self._snapshot_due(state.step):
                        fw.truncate_after(state.step - 1)  # the previous session's final snapshot: off schedule
            if not resumed:
                row = self._observe(state)
                ts.append(self._row(row))
                if fw is not None:
                    fw.append(state, self.clock.now(state), state.step, state.extra["x0"])
                self._checkpoint(state)
        stepper = make_stepper(self.backend, self.params, self.grid, self.clock.dt, self.setup.boundaries,
                               self.setup.damping_profile(state.extra["x0"], state.extra["x_tip"]),
                               phi_substeps=cfg.time.phi_substeps, check_stability=False)
        ck_every = max(self.every, int(math.ceil(cfg.output.checkpoint_every / self.every)) * self.every)
        wall0 = _time.perf_counter()
        wall_prev = state.extra.get("wall", 0.0)
        last_ck_wall = wall0
        bar = self._progress(state)
        self.status, reason = "running", ""
        steps_done = 0
        stepping = observing = False
        pending = bool(state.extra.pop("pending_tick", False))
        with _Signals() as sigs:
            try:
                while True:
                    if pending:  # the tick a failure interrupted after its step (see below): finish it, no step
                        n = state.step % self.every or self.every
                        t_tick = _time.perf_counter()
                    else:
                        stop = self._stop_reason(state, wall0)
                        if stop:
                            self.status, reason = stop
                            break
                        if sigs.received is not None:
                            self.status = "interrupted"
                            reason = f"signal {signal.Signals(sigs.received).name}"
                            break
                        n = self.every - state.step % self.every
                        if cfg.run.max_steps is not None:
                            n = min(n, cfg.run.max_steps - state.step)
                        t_tick = _time.perf_counter()
                        stepping = True
                        with np.errstate(all="ignore"):  # a blow-up is reported once, by _check_health
                            stepper.step(state, n)
                        stepping = False
                        steps_done += n
                    pending = False
                    observing, extra0 = True, copy.deepcopy(state.extra)  # what the observation may change
                    self.hooks.call("after_step", self, state)
                    self._check_health(state)  # non-finite values, before any diagnostic meets them
                    row = self._observe(state)
                    self._check_health(state, row)  # runaway
                    observing = False  # from here on the tick changes the fields (shift, kick)
                    if self.setup.treadmill_shift(state, row["x_tip"], t=row["t"]):  # book the energy the shift exchanged
                        after = observed_energies(state, self.params, self.grid)
                        state.extra["treadmill"] += row["T"] + row["U"] - after["T"] - after["U"]
                    stepper.damping = self.setup.damping_profile(state.extra["x0"], state.extra["x_tip"])
                    self._eta = stepper.damping
                    self._maybe_kick(state, row)
                    state.extra["wall"] = wall_prev + (_time.perf_counter() - wall0)
                    if ts is not None:
                        self.hooks.call("before_row", self, row)
                        ts.append(self._row(row))
                        if (fw is not None and self._snapshot_due(state.step, n)
                                and not (fw.count and fw.steps()[-1] == state.step)):  # (a finished pending tick)
                            fw.append(state, row["t"], state.step, state.extra["x0"])
                        if state.step % ck_every == 0 or _time.perf_counter() - last_ck_wall > cfg.output.checkpoint_wall_seconds:
                            self._checkpoint(state)
                            last_ck_wall = _time.perf_counter()
                    self._update_progress(bar, row, n, _time.perf_counter() - t_tick)
            except RunStopped as exc:
                self.status, reason = exc.status, str(exc)
                self.log(f"run stopped: {reason}")
            except Exception as exc:
                # A failure after a completed step, in its observation (a diagnostic): the fields are whole and
                # state.extra is restored to what the step left, so the state is checkpointed below marked
                # ``pending_tick`` and --resume first finishes that tick — bitwise as if nothing had happened.
                # Inside a step, or once the tick has changed the fields, the last checkpoint stands.
                if stepping or not observing or not state.is_finite():
                    raise
                state.extra.clear()
                state.extra.update(extra0)
                state.extra["pending_tick"] = True
                self.status = "error"
                reason = (f"{type(exc).__name__} after step {state.step}, t = {self.clock.now(state):.6g}: {exc} "
                          f"(the state of step {state.step} is checkpointed: --resume continues from it)")
                self.log(f"run stopped: {reason}")
            finally:
                if bar is not None:
                    bar.close()
            wall = _time.perf_counter() - wall0
            if self.status not in ("non-finite", "runaway") and self.rundir is not None:
                state.extra["wall"] = wall_prev + wall
                self._checkpoint(state)
                if fw is not None and not (fw.count and fw.steps()[-1] == state.step):
                    try:  # the final state, so that the figures (and fields.zarr) show the result
                        fw.append(state, self.clock.now(state), state.step, state.extra["x0"])
                    except OutputError as exc:  # the checkpoint above is what matters
                        self.log(f"fields: final snapshot not written ({exc})")
            summary = self._summary(state, reason, wall, steps_done)
            if ts is not None:
                ts.close()
            if fw is not None:
                fw.close()
            if self.rundir is not None:
                self.rundir.write_summary(summary)
                if cfg.output.figures and self.status not in ("non-finite",):
                    try:
                        from .plots import run_figures

                        run_figures(self.rundir.path)
                    except Exception as exc:  # figures must never lose a run
                        self.log(f"figures: not written ({exc})")
        return summary

    def _continue_columns(self, path: Path) -> None:
        """A run resumed from an older version keeps its time series' columns (a subset of today's)."""
        if not path.is_file():
            return
        with open(path, newline="") as fh:
            header = next(csv.reader(fh), None)
        if header and header != self.columns and set(header) <= set(self.columns):
            self.log(f"timeseries: continuing the run's own columns (without {sorted(set(self.columns) - set(header))})")
            self.columns = list(header)

    def _row(self, row: dict) -> dict:
        """``row`` restricted to the time series' columns."""
        return {k: row[k] for k in self.columns if k in row}

    def _maybe_kick(self, state, row) -> None:
        """Apply the configured one-off lateral kick at the first observation at or after its time."""
        if self.kick is None or not self.kick.due(row["t"], "kicked_at_step" in state.extra):
            return
        if not (np.isfinite(row["x_tip"]) and np.isfinite(row["y_tip"])):
            return  # no tip to kick yet: try again at the next observation
        peak = self.kick.apply(state.vy, self.grid.spacing, state.extra["x0"], self.setup.y0,
                               row["x_tip"], row["y_tip"])
        state.extra["kicked_at_step"] = state.step
        self.log(f"kick: v_y += {peak:.3g} c_s (σ = {self.kick.radius:g}ξ) at the tip "
                 f"(x = {row['x_tip']:.2f}ξ, y = {row['y_tip']:.3f}ξ), t = {row['t']:.2f}, step {state.step}")

    def _snapshot_due(self, step: int, n: int | None = None) -> bool:
        """Is a field snapshot scheduled at the tick of ``n`` steps ending at ``step``: a multiple of
        the snapshot interval in (t − nΔt, t], always so when the interval is ≤ nΔt (t/interval may
        overflow)? ``n`` None: the tick that ends at ``step`` (ticks end at multiples of
        output.timeseries_every or at run.max_steps); step 0 is always due."""
        if step == 0:
            return True
        n = (step % self.every or self.every) if n is None else n
        fe, t, span = self.fields_every, self.clock.at(step), self.clock.span(n)
        return fe <= span or math.floor(t / fe + 1e-9) > math.floor((t - span) / fe + 1e-9)

    def _fields_attrs(self) -> dict:
        """fields.zarr's root attributes: model parameters, configuration and hash, snapshot interval."""
        return {"model": self.params.as_dict(), "config": self.cfg.to_toml(), "config_hash": self.hash,
                "fields_every": self.fields_every, "dynfrac_version": __version__}

    def _stop_reason(self, state, wall0):
        cfg = self.cfg
        ex = state.extra
        t = self.clock.now(state)
        d = (ex["x_tip"] - ex["x_tip0"]) / self.setup.height if np.isfinite(ex["x_tip"]) else 0.0
        if d >= cfg.run.max_distance:
            return "finished", f"crack ran d/H = {d:.3f} ≥ {cfg.run.max_distance:g}"
        if cfg.run.max_time is not None and t >= cfg.run.max_time - 1e-12:
            return "finished", f"t = {t:.6g} ≥ max_time"
        if cfg.run.max_steps is not None and state.step >= cfg.run.max_steps:
            return "finished", f"step {state.step} ≥ max_steps"
        if cfg.run.stop_after_split is not None and state.step > 0:
            split = self._split_check(state)
            if split is not None:
                return "finished", split
        if self.setup.crack_at_end(state, ex["x_tip"]):
            return "finished", "crack reached the end of the box"
        if cfg.run.wall_clock_limit is not None and _time.perf_counter() - wall0 >= cfg.run.wall_clock_limit:
            return "wall-clock-limit", f"wall-clock limit {cfg.run.wall_clock_limit:g} s reached (resumable)"
        return None

    def _split_check(self, state):
        """run.stop_after_split: on ticks that cross a multiple of SPLIT_CHECK_INTERVAL (a function of the
        step alone, so a resumed run checks at the same steps), the reason to stop or None."""
        t, t_prev = self.clock.now(state), self.clock.at(state.step - self.every)
        k = SPLIT_CHECK_INTERVAL
        if math.floor(t / k + 1e-9) <= math.floor(t_prev / k + 1e-9):
            return None
        try:
            si = snapshot_split(np.asarray(state.phi, dtype=np.float64), self.setup, state.extra["x0"])
        except Exception:  # noqa: BLE001 - a degenerate field is "not split"
            return None
        if not si.split or len(si.branches) < 2:
            return None
        # two live branches: the leader this far past the split, the next one at least half as far
        # (a frustrated side branch that stalls does not stop the run)
        past = sorted((b.x - si.split_x for b in si.branches), reverse=True)
        limit = self.cfg.run.stop_after_split
        if past[0] < limit or past[1] < 0.5 * limit:
            return None
        return (f"tip-split at x = {si.split_x:.1f} ξ, branches {past[0]:.1f} and {past[1]:.1f} ξ past it "
                f"(stop_after_split = {limit:g})")

    # ------------------------------------------------------------------ progress / summary
    def _time_step_line(self) -> str:
        """Δt, how it was chosen, and the binding stability limit (one line, logged once per session)."""
        rep = self.cfg.time_step_report()
        k = rep["phi_substeps"]
        how = (f"auto: {rep['auto_fraction']:g} × the {rep['chosen_by'].replace('_', '-')} limit"
               if rep["rule"] == "auto" else "given")
        binding = rep["binding"].replace("_", "-") + (f" ({k} φ sub-steps)" if rep["binding"] == "diffusion" and k > 1
                                                     else "")
        return (f"time step: Δt = {rep['dt']:.4g} ξ/c_s ({how}), {k} φ sub-step{'s' if k != 1 else ''}; binding "
                f"stability limit: {binding}, Δt_max = {rep['dt_max']:.4g}, Δt = {rep['fraction_of_limit']:.0%} of it "
                f"(limits: elastic {rep['elastic']:.4g}, light-mass {rep['light_mass']:.4g}, diffusion "
                f"{rep['diffusion']:.4g} per φ sub-step)")

    def _progress(self, state):
        self.log(self._time_step_line())
        if not self.cfg.run.progress:
            return None
        from collections import deque

        from tqdm import tqdm

        # the bar shows the fraction done of the stop rule expected to end the run first (see _time_left)
        bar = tqdm(total=1.0, bar_format="{percentage:3.0f}%|{bar}| {desc}", file=sys.stderr,
                   dynamic_ncols=True, mininterval=0.5)
        self._prog_wall0 = _time.perf_counter()
        d = (state.extra["x_tip"] - state.extra["x_tip0"]) / self.setup.height
        self._prog_d0 = d if np.isfinite(d) else 0.0
        # (wall, step, d/H) after each tick; rates come from ticks only (the first one includes the JIT compile)
        self._prog_samples = deque(maxlen=256)
        return bar

    #: wall seconds of recent ticks the progress rates are measured over
    PROGRESS_RATE_WINDOW = 30.0

    def _time_left(self, step: int, t: float, d: float, now: float, tick_rate: float = float("nan")):
        """For each stop rule in force, (name, fraction done, wall seconds left at the recent rate, text),
        and the recent steps/s. The rates are measured over the ticks of the last PROGRESS_RATE_WINDOW wall
        seconds (``tick_rate``, the steps/s of the latest tick, until two ticks are in); the binding rule —
        the one that ends the run first — is the one with the fewest seconds left."""
        run = self.cfg.run
        ticks = list(self._prog_samples)
        samples = [x for x in ticks if now - x[0] <= self.PROGRESS_RATE_WINDOW]
        if len(samples) < 2:  # slow ticks: the last two
            samples = ticks[-2:]
        if len(samples) >= 2 and samples[-1][0] > samples[0][0]:
            span = samples[-1][0] - samples[0][0]
            steps_rate = (samples[-1][1] - samples[0][1]) / span
            dist_rate = (samples[-1][2] - samples[0][2]) / span
        else:
            steps_rate, dist_rate = tick_rate, float("nan")

        def left(remaining, rate):
            if remaining <= 0:
                return 0.0
            return remaining / rate if np.isfinite(rate) and rate > 0 else float("inf")

        rules = [("distance", min(1.0, max(0.0, d / run.max_distance)) if run.max_distance > 0 else 1.0,
                  left(run.max_distance - d, dist_rate), f"d/H {d:.3f}/{run.max_distance:g}")]
        if run.max_steps is not None:
            rules.append(("max_steps", min(1.0, step / run.max_steps) if run.max_steps > 0 else 1.0,
                          left(run.max_steps - step, steps_rate), f"step {step}/{run.max_steps}"))
        if run.max_time is not None:
            rules.append(("max_time", min(1.0, t / run.max_time) if run.max_time > 0 else 1.0,
                          left(run.max_time - t, self.clock.span(steps_rate)), f"t {t:.4g}/{run.max_time:g}"))
        if run.wall_clock_limit is not None:
            used = now - self._prog_wall0
            rules.append(("wall_clock_limit", min(1.0, used / run.wall_clock_limit) if run.wall_clock_limit > 0
                          else 1.0, max(0.0, run.wall_clock_limit - used),
                          f"wall {used:.0f}/{run.wall_clock_limit:g} s"))
        return rules, steps_rate

    @staticmethod
    def _fmt_seconds(sec: float) -> str:
        if not np.isfinite(sec):
            return "?"
        sec = int(round(sec))
        h, rem = divmod(sec, 3600)
        m, s_ = divmod(rem, 60)
        return f"{h}:{m:02d}:{s_:02d}" if h else f"{m:02d}:{s_:02d}"

    def _update_progress(self, bar, row, n, dt_wall):
        if bar is None:
            return
        now = _time.perf_counter()
        d = row["d_over_H"] if np.isfinite(row["d_over_H"]) else (
            self._prog_samples[-1][2] if self._prog_samples else self._prog_d0)
        self._prog_samples.append((now, row["step"], d))
        rules, steps_rate = self._time_left(row["step"], row["t"], d, now, n / dt_wall if dt_wall > 0 else float("nan"))
        name, frac, secs, text = min(rules, key=lambda r: (r[2], -r[1]))
        if not np.isfinite(secs):  # no rule can be predicted yet (e.g. the crack has not started): the distance
            name, frac, secs, text = rules[0]
        bar.n = frac
        others = "" if name == "distance" else f" d/H={d:.3f}"
        v = f"{row['v']:.3f}" if np.isfinite(row["v"]) else "–"
        rate = f"{steps_rate:,.0f}" if np.isfinite(steps_rate) else "?"
        bar.set_description_str(f"{text} [{self._fmt_seconds(now - self._prog_wall0)}<{self._fmt_seconds(secs)} "
                                 f"by {name}]{others} t={row['t']:.1f} v/c_s={v} y_tip={row['y_tip']:+.2f} "
                                 f"{rate} steps/s", refresh=False)
        bar.refresh()

    def _wave_speeds(self) -> dict:
        """c_s, c_R (and c_d) of the prestretched far field (dynfrac.model.waves), for summary.json."""
        from .model.waves import far_field_speeds

        try:
            sp = far_field_speeds(self.params.energy, float(self.setup.strain), self.params.j_min)
        except (ValueError, ArithmeticError):  # noqa: BLE001 - a speed that cannot be computed is null
            return {"c_s_prestretched": None, "c_R_prestretched": None, "wave_speeds": None}
        return {"c_s_prestretched": sp["c_s_prestretched"], "c_R_prestretched": sp["c_R_prestretched"],
                "wave_speeds": sp}

    def _summary(self, state, reason, wall, steps_done) -> dict:
        ex = state.extra
        return {
            "status": self.status,
            "reason": reason,
            "step": state.step,
            "t": self.clock.now(state),
            "x_tip": ex.get("x_tip"),
            "y_tip": ex.get("y_tip"),
            "v": ex.get("v"),
            "v_max": ex.get("v_max"),
            "d_over_H": (ex["x_tip"] - ex["x_tip0"]) / self.setup.height if np.isfinite(ex["x_tip"]) else None,
            "x_offset": ex.get("x0"),
            "dissipated": state.dissipated,
            "setup": self.setup.describe(),
            "model": self.params.as_dict(),
            "relaxation": self.relax_report,
            **self._wave_speeds(),
            "events": list(ex.get("events", [])),
            "treadmill_capped": ex.get("treadmill_capped", 0),
            "time_step": self.cfg.time_step_report(),
            "startup": self.startup,
            "backend": self.backend,
            "dtype": str(self.dtype),
            "config_hash": self.hash,
            "fields_every": getattr(self, "fields_every", None),
            "version": __version__,
            "wall_seconds_this_session": wall,
            "wall_seconds_total": ex.get("wall"),
            "steps_this_session": steps_done,
            "node_steps_per_second": steps_done * self.grid.nodes / wall if wall > 0 else None,
        }


def run(config, out=None, **kw) -> dict:
    """Run ``config`` (a Config or a path to TOML) into ``out``; returns the summary."""
    from .io import load_config

    if not hasattr(config, "model_params"):
        config = load_config(config)
    return Simulation(config, out, **kw).run()
