"""Running a sweep: ``run_sweep`` runs every point of a sweep (``dynfrac.studies.spec``) through an
executor (``dynfrac.studies.executors``) into a sweep directory and writes the results table
(``dynfrac.studies.results``); ``SweepResult`` is what it did.

The sweep directory
===================
::

    <out>/
      sweep.json             the resolved sweep: axes, linked keys, every point and its values
      points/<index>-<label>/  one dynfrac run directory per point (config.toml, timeseries.csv,
                             checkpoints/, summary.json, …, exactly as ``dynfrac run`` writes it), plus
                             log.txt (the run's messages), point.json (sessions, analysis, host) and,
                             for a failed point, error.txt
      results.csv            one row per point, sorted by index (columns: ``dynfrac.studies.results``)
      results.zarr/          the same as an xarray Dataset over the axes (``open_results``)
      timings.csv            wall times, throughput and host per point (not part of the results)
      figure.png             the study figure, when the sweep names a ``plot``

``<label>`` joins the short names and values of the axes, e.g. ``003-w_over_gamma0-2.5_beta-0.28``.

Each point runs exactly as ``dynfrac run`` would (``dynfrac.simulation.Simulation``). Re-running a
sweep into the same directory continues it: a point whose summary.json says ``finished`` with the
configuration hash of the point is skipped (only ``finished``: points stopped by the wall-clock limit,
interrupted, or stopped on a non-finite or runaway state are run again, resuming from their newest
checkpoint), a point with checkpoints resumes from the newest one, and the others start. A point
whose directory holds a *different* configuration is reported as an error (remove the directory or
use another ``--out``). Failures (an exception in a run, a lost worker) are recorded in
``points/<p>/error.txt`` and in the table; they never stop the sweep.

After a run, ``dynfrac.analysis.analyze_run`` (when that module is installed) measures the crack
state, λ, A, v_c, the split half-angle, Γ and ℓ; its result is read from ``summary["analysis"]`` (or
point.json). Points analysed before are not analysed again.
"""
from __future__ import annotations

import csv
import io
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from . import executors as ex
from .results import FAILED_STATUSES, _cell, _num, _read_json, collect_rows, open_results, point_row, write_results
from .spec import Point, SweepError, SweepSpec, load_sweep, point_config

__all__ = ["SweepResult", "run_sweep"]


def _write_timings(spec: SweepSpec, out: Path, executor: str) -> None:
    from dynfrac.io import atomic_write_text

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["index", "point", "last_outcome", "sessions", "wall_seconds_total", "wall_seconds_last_session",
                "steps_last_session", "node_steps_per_second", "task_seconds", "host", "pid", "executor"])
    for p in spec.points():
        pdir = out / "points" / p.dirname
        s = _read_json(pdir / "summary.json") or {}
        pj = _read_json(pdir / "point.json") or {}
        w.writerow([p.index, p.dirname, pj.get("last_outcome", ""), pj.get("sessions", ""),
                    _cell(_num(s.get("wall_seconds_total"))), _cell(_num(s.get("wall_seconds_this_session"))),
                    s.get("steps_this_session", ""), _cell(_num(s.get("node_steps_per_second"))),
                    _cell(_num(pj.get("task_seconds"))), pj.get("host", ""), pj.get("pid", ""),
                    pj.get("executor", executor)])
    atomic_write_text(out / "timings.csv", buf.getvalue())


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the table rows, where it lies, and counts."""

    spec: SweepSpec
    out_dir: Path
    rows: list[dict]
    ran: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    interrupted: bool = False

    @property
    def table(self) -> Path:
        return self.out_dir / "results.csv"

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.rows if r["status"] in FAILED_STATUSES]

    @property
    def counts(self) -> dict[str, int]:
        c: dict[str, int] = {}
        for r in self.rows:
            c[r["status"]] = c.get(r["status"], 0) + 1
        return c

    @property
    def ok(self) -> bool:
        return not self.failed and not self.interrupted and all(r["status"] == "finished" for r in self.rows)

    def dataset(self):
        return open_results(self.out_dir)


def _already_done(pdir: Path, chash: str) -> bool:
    """Finished with this configuration hash, and analysed (or no analysis module)."""
    s = _read_json(pdir / "summary.json")
    if not isinstance(s, Mapping) or s.get("status") != "finished" or s.get("config_hash") != chash:
        return False
    if (pdir / "error.txt").exists():
        return False
    if not ex.analysis_available():
        return True
    pj = _read_json(pdir / "point.json") or {}
    return "analysis" in s or "analysis" in pj or "analysis_error" in pj


def run_sweep(sweep, out_dir: str | Path, executor: str = "local", workers: int = 0,
              dask_address: str | None = None, backend: str | None = None, *, client=None,
              threads: int | None = None, retries: int = 2, log: Callable[[str], None] | None = None,
              on_point: Callable[[dict, int, int], None] | None = None, command_line: list[str] | None = None,
              base_dir: str | Path | None = None) -> SweepResult:
    """Run every point of a sweep into ``out_dir`` and write the results table.

    Args:
      sweep: path to a sweep TOML file, a parsed sweep dict, or a :class:`SweepSpec`.
      out_dir: the sweep directory (created; re-running into it continues the sweep).
      executor: "local" (a pool of ``workers`` processes, 0 = one per core), "dask" (a Dask
        distributed cluster: ``dask_address``, or ``client``, or a LocalCluster of ``workers``
        processes when neither is given) or "serial" (in this process, one point after another).
      backend: force ``run.backend`` of every point ("cpu", "reference", "cuda").
      threads: numba threads per point (default: cores / concurrent points on the host).
      retries: local: times a broken worker pool is rebuilt; dask: task retries.
      log: callable for one-line progress messages (default: stderr).
      on_point: callback(record, n_done, n_total) after each point.

    Raises SweepError for a malformed sweep (nothing runs). Point failures never raise: they are
    recorded in the table. KeyboardInterrupt is re-raised after the running points have stopped at
    their next tick (with a checkpoint) and the table has been written.
    """
    from dynfrac.io import ConfigError, atomic_write_json, atomic_write_text, config_hash, config_to_toml

    log = log or (lambda m: print(m, file=sys.stderr, flush=True))
    spec = load_sweep(sweep, base_dir=base_dir)
    if executor not in ("local", "dask", "serial"):
        raise SweepError("executor", f"must be \"local\", \"dask\" or \"serial\", got {executor!r}")
    if not isinstance(workers, int) or workers < 0:
        raise SweepError("workers", f"must be an integer ≥ 0 (0 = one per core), got {workers!r}")
    if backend is not None and backend not in ("cpu", "reference", "cuda"):
        raise SweepError("backend", f"must be \"cpu\", \"reference\" or \"cuda\", got {backend!r}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise SweepError(str(out), "exists and is not a directory")
    points = spec.points()
    invalid: dict[int, str] = {}
    tasks: list[dict] = []
    skipped: list[int] = []
    configs = {}
    for p in points:  # validate everything before anything runs
        try:
            configs[p.index] = point_config(spec, p, backend)
        except ConfigError as e:
            invalid[p.index] = str(e)
    try:
        (out / "points").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise SweepError(str(out), f"cannot create the sweep directory: {e.strerror or e}") from None
    atomic_write_json(out / "sweep.json", {**spec.to_dict(),
                                           "points": [{"index": p.index, "point": p.dirname, "values": p.values}
                                                      for p in points]})
    for p in points:
        pdir = out / "points" / p.dirname
        if p.index in invalid:
            pdir.mkdir(parents=True, exist_ok=True)
            atomic_write_text(pdir / "error.txt", f"invalid configuration: {invalid[p.index]}\n")
            continue
        cfg = configs[p.index]
        chash = config_hash(cfg)
        if _already_done(pdir, chash):
            skipped.append(p.index)
            continue
        tasks.append({"index": p.index, "point": p.dirname, "point_dir": str(pdir.resolve()), "values": p.values,
                      "config_toml": config_to_toml(cfg), "config_hash": chash, "threads": threads,
                      "command_line": list(command_line if command_line is not None else sys.argv),
                      "executor": executor})
    n_total = len(points)
    done = 0
    fallbacks: dict[int, dict] = {}
    ran: list[int] = []

    def _line(p: Point, rec: dict | None, row: dict) -> str:
        st = row["status"]
        if st == "invalid":
            what = f"invalid: {row['error']}"
        elif st == "error":
            what = f"error: {row['error']}"
        elif st == "pending":
            what = "not run"
        else:
            what = f"{st} ({row['reason']}); step {row['steps']}, t = {_short(row['t'])}, " \
                   f"v_max = {_short(row['v_max'])}, d/H = {_short(row['d_over_H'])}"
            if row.get("state"):
                what += f", {row['state']}"
        if rec is None:
            what = "already finished (skipped): " + what
        elif rec.get("wall_seconds") is not None:
            what += f" [{rec['wall_seconds']:.1f} s]"
        return f"dynfrac: sweep [{done}/{n_total}] point {p.dirname}: {what}"

    by_index = {p.index: p for p in points}
    rows = collect_rows(spec, out, invalid)  # the table so far; updated point by point
    for i in sorted(list(invalid) + skipped):
        done += 1
        log(_line(by_index[i], None if i in skipped else {}, rows[i]))
        if on_point is not None:
            on_point({"index": i, "outcome": "invalid" if i in invalid else "skipped"}, done, n_total)

    def _on_result(rec: dict) -> None:
        nonlocal done
        done += 1
        i = rec["index"]
        ran.append(i)
        fallbacks[i] = rec
        rows[i] = point_row(spec, by_index[i], out, None, rec)
        log(_line(by_index[i], rec, rows[i]))
        if on_point is not None:
            on_point(rec, done, n_total)
        try:  # a partial table after every point (a killed sweep leaves one)
            write_results(spec, out, rows, zarr=False)
        except OSError:
            pass

    interrupted = False
    if tasks:
        runner = ex.make_executor(executor, workers=workers, threads=threads, retries=retries,
                                  dask_address=dask_address, client=client, log=log)
        try:
            runner.run(tasks, _on_result)
        except KeyboardInterrupt:
            interrupted = True
    rows = collect_rows(spec, out, invalid, fallbacks)
    write_results(spec, out, rows)
    _write_timings(spec, out, executor)
    result = SweepResult(spec, out, rows, ran=sorted(ran), skipped=skipped, interrupted=interrupted)
    if interrupted:
        raise KeyboardInterrupt
    return result


def _short(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)
