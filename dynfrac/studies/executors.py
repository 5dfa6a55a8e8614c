"""Where the points of a sweep run.

``run_point(task)`` runs one point into its run directory exactly as ``dynfrac run`` would and
returns a small record; the executors only decide where it runs:

- :class:`LocalExecutor`: a ``concurrent.futures.ProcessPoolExecutor`` with the *spawn* start
  method, one worker per core unless told, numba threads per worker = cores / workers. Workers run
  in their own process group (a Ctrl-C reaches the sweep process, which then stops every running
  point at its next tick, with a checkpoint) and are told when the sweep process dies (Linux
  ``PR_SET_PDEATHSIG`` with SIGUSR1, turned into one SIGTERM: the running point checkpoints and stops
  at its next tick, and the worker exits without starting another), so a killed sweep (even with
  SIGKILL) leaves no orphan run behind. A worker that dies
  (out of memory, killed) breaks the pool; the pool is rebuilt up to ``retries`` times for the
  points not yet done, which resume from their checkpoints.
- :class:`DaskExecutor`: a ``distributed.Client``; one task per point (``pure=False``, ``retries``).
  Results come back through the run directories, so the workers and the client must share a file
  system; a lost worker loses at most the unfinished part of its point (since its last checkpoint),
  which Dask reschedules. numba threads per task = the host's cores / the Dask threads on that host.
- :class:`SerialExecutor`: in this process, one point after another (debugging, small sweeps).

A point directory is locked (``flock`` on ``.lock``) while a process runs it, so two sweeps (or a
retried task and a straggler) never write the same run directory at once: the second waits.
"""
from __future__ import annotations

import os
import platform
import signal
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path

from .spec import SweepError

__all__ = ["run_point", "analysis_available", "make_executor", "LocalExecutor", "DaskExecutor", "SerialExecutor",
           "host_cores"]

RecordCallback = Callable[[dict], None]


def host_cores() -> int:
    """Cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - non-Linux
        return os.cpu_count() or 1


def analysis_available() -> bool:
    """Whether ``dynfrac.analysis.analyze_run`` can be imported."""
    import importlib.util

    try:
        return importlib.util.find_spec("dynfrac.analysis") is not None
    except (ImportError, ValueError):
        return False


# --------------------------------------------------------------------------- the task
class _PointLock:
    """Exclusive flock on <point>/.lock (waits, with a message, if another process holds it)."""

    def __init__(self, pdir: Path, log):
        self.path = pdir / ".lock"
        self.log = log
        self.fd = None

    def __enter__(self):
        import fcntl

        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.log(f"waiting for another process that is running {self.path.parent.name}")
            fcntl.flock(self.fd, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        import fcntl

        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None


def _file_logger(path: Path):
    def log(msg: str) -> None:
        stamp = time.strftime("%Y-%m-%d %H:%M:%S")
        try:
            with open(path, "a", encoding="utf-8") as f:
                f.write(f"{stamp} {msg}\n")
        except OSError:
            pass

    return log


def _set_threads(task: dict) -> None:
    n = task.get("threads")
    by_worker = task.get("threads_by_worker")
    if not n and by_worker:
        try:
            from distributed import get_worker

            w = get_worker()
            n = by_worker.get(w.address) or max(1, host_cores() // max(1, w.state.nthreads))
        except (ImportError, ValueError):
            n = None
    if n:
        try:
            import numba

            numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
        except Exception:  # noqa: BLE001 - threads are a performance detail
            pass


def _analyze(pdir: Path, figures: bool = True):
    """(analysis dict or None, error text or None); (None, None) when dynfrac.analysis is absent.

    Figures of the analysis are drawn when the run's ``output.figures`` is true."""
    try:
        from dynfrac.analysis import analyze_run
    except ModuleNotFoundError as e:
        if e.name in ("dynfrac.analysis", "dynfrac"):
            return None, None
        return None, f"{type(e).__name__}: {e}"
    except Exception as e:  # noqa: BLE001 - a broken analysis module must not lose the run
        return None, f"{type(e).__name__}: {e}"
    try:
        import inspect

        try:
            takes_figures = "figures" in inspect.signature(analyze_run).parameters
        except (TypeError, ValueError):
            takes_figures = False
        res = analyze_run(pdir, figures=figures) if takes_figures else analyze_run(pdir)
    except Exception as e:  # noqa: BLE001
        return None, " ".join(f"{type(e).__name__}: {e}".split())
    if isinstance(res, dict):
        a = res.get("analysis", res)
        return (a if isinstance(a, dict) else {"value": a}), None
    return None, f"analyze_run returned {type(res).__name__}, not a dict"


def _summary_subset(s: dict | None) -> dict | None:
    if not isinstance(s, dict):
        return None
    keys = ("status", "reason", "step", "t", "v_max", "d_over_H", "config_hash",
            "wall_seconds_this_session", "wall_seconds_total", "node_steps_per_second", "steps_this_session")
    return {k: s.get(k) for k in keys if k in s}


_PARENT_PID: int | None = None  # set in local pool workers: the sweep process
_PARENT_GONE = False
_INTERRUPTED = False  # a pool worker whose point was interrupted starts no further point
_PARENT_DEATH_SIGNAL = signal.SIGUSR1


def _orphaned() -> bool:
    """A local pool worker whose sweep process has died (it must not start or report anything)."""
    return _PARENT_GONE or (_PARENT_PID is not None and os.getppid() != _PARENT_PID)


def _on_parent_death(signum, frame) -> None:
    """The sweep process died: stop the running point once, as a SIGTERM would (the kernel may send the
    death signal once per exiting thread of the parent; a second SIGTERM would abort the run unsaved)."""
    global _PARENT_GONE
    if _PARENT_GONE:
        return
    _PARENT_GONE = True
    os.kill(os.getpid(), signal.SIGTERM)  # the run loop checkpoints and stops at its next tick


def run_point(task: dict) -> dict:
    """Run one sweep point (``task`` as built by ``run_sweep``) and return its record.

    The record: index, point, outcome ("ran", "resumed", "skipped", "analyzed", "error"), status,
    reason, error (one line or None), wall_seconds, summary (a subset of summary.json), analysis.
    Never raises for a failure of the run itself: it writes <point>/error.txt and returns the record.
    """
    import json

    from dynfrac.io import atomic_write_json, atomic_write_text, config_from_toml

    global _INTERRUPTED
    if _orphaned():  # a task queued before the sweep process died
        os._exit(0)
    if _INTERRUPTED and _PARENT_PID is not None:  # queued before the sweep was interrupted: not started
        return {"index": task["index"], "point": task["point"], "outcome": "cancelled", "status": "pending",
                "reason": "", "error": None, "wall_seconds": None, "summary": None, "analysis": None}
    t0 = time.perf_counter()
    pdir = Path(task["point_dir"])
    pdir.mkdir(parents=True, exist_ok=True)
    log = _file_logger(pdir / "log.txt")
    rec = {"index": task["index"], "point": task["point"], "outcome": "error", "status": "error", "reason": "",
           "error": None, "wall_seconds": None, "summary": None, "analysis": None}
    _set_threads(task)
    with _PointLock(pdir, log):
        pj_path = pdir / "point.json"
        try:
            pj = json.loads(pj_path.read_text(encoding="utf-8"))
            if not isinstance(pj, dict):
                pj = {}
        except (OSError, ValueError):
            pj = {}
        pj.update({"index": task["index"], "point": task["point"], "values": task.get("values", {}),
                   "config_hash": task["config_hash"]})
        pj.setdefault("sessions", 0)
        (pdir / "error.txt").unlink(missing_ok=True)
        summary = None
        try:
            cfg = config_from_toml(task["config_toml"], source=f"{task['point']} configuration")
            old = _read(pdir / "summary.json")
            if isinstance(old, dict) and old.get("status") == "finished" and old.get("config_hash") == task["config_hash"]:
                summary, outcome = old, "skipped"
                log("already finished: not run again")
            else:
                from dynfrac.simulation import Simulation

                resume = (pdir / "checkpoints").is_dir() and any((pdir / "checkpoints").glob("ckpt_*.npz"))
                log(f"{'resuming' if resume else 'starting'} point {task['point']} (pid {os.getpid()}, "
                    f"host {platform.node()})")
                sim = Simulation(cfg, pdir, resume=resume, log=log,
                                 command_line=list(task.get("command_line") or []) + [f"[point {task['index']}]"])
                pj["sessions"] = int(pj.get("sessions", 0)) + 1
                summary = sim.run()
                outcome = "resumed" if resume else "ran"
                log(f"run {summary['status']}: {summary.get('reason', '')}")
                if summary.get("status") == "interrupted":
                    _INTERRUPTED = True
            if summary.get("status") == "finished" and "analysis" not in summary and (
                    outcome != "skipped" or not ("analysis" in pj or "analysis_error" in pj)):
                analysis, aerr = _analyze(pdir, figures=cfg.output.figures)
                if aerr is not None:
                    pj["analysis_error"] = aerr
                    pj.pop("analysis", None)
                    log(f"analysis failed: {aerr}")
                elif analysis is not None:
                    pj.pop("analysis_error", None)
                    if outcome == "skipped":
                        outcome = "analyzed"
                    newer = _read(pdir / "summary.json")  # analyze_run stores summary["analysis"] itself
                    if isinstance(newer, dict) and isinstance(newer.get("analysis"), dict):
                        summary = newer
                        pj.pop("analysis", None)
                    else:  # an analysis that only returns its result: keep it beside the run
                        pj["analysis"] = analysis
            rec.update(outcome=outcome, status=summary.get("status"), reason=summary.get("reason", ""),
                       summary=_summary_subset(summary), analysis=summary.get("analysis", pj.get("analysis")))
        except KeyboardInterrupt:
            _INTERRUPTED = True
            log("interrupted (second signal): the newest checkpoint is kept")
            raise
        except Exception as e:  # noqa: BLE001 - recorded, never lost
            msg = " ".join(f"{type(e).__name__}: {e}".split())
            from dynfrac.io import ConfigMismatch

            if isinstance(e, ConfigMismatch):
                msg = (f"ConfigMismatch: {pdir} holds a run of a different configuration (differs in: "
                       f"{', '.join(e.keys) or 'unknown keys'}); remove that directory to recompute the point, "
                       "or sweep into another --out")
            tb = traceback.format_exc()
            try:
                atomic_write_text(pdir / "error.txt", f"{msg}\n\n{tb}")
            except OSError:
                pass
            log(f"error: {msg}")
            rec.update(outcome="error", status="error", error=msg)
        wall = time.perf_counter() - t0
        rec["wall_seconds"] = wall
        pj.update({"last_outcome": rec["outcome"], "task_seconds": wall, "host": platform.node(), "pid": os.getpid(),
                   "executor": task.get("executor", "")})
        try:
            atomic_write_json(pj_path, pj)
        except OSError:
            pass
    if _orphaned():  # nobody to report to (and the pool's queues would block this process forever)
        os._exit(0)
    return rec


def _read(path: Path):
    import json

    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _error_record(task: dict, msg: str) -> dict:
    """Record (and write error.txt) for a point whose task failed outside run_point (lost worker)."""
    from dynfrac.io import atomic_write_text

    msg = " ".join(msg.split())
    try:
        Path(task["point_dir"]).mkdir(parents=True, exist_ok=True)
        atomic_write_text(Path(task["point_dir"]) / "error.txt", msg + "\n")
    except OSError:
        pass
    return {"index": task["index"], "point": task["point"], "outcome": "error", "status": "error", "reason": "",
            "error": msg, "wall_seconds": None, "summary": None, "analysis": None}


# --------------------------------------------------------------------------- local processes
def _init_worker(parent_pid: int, threads: int | None) -> None:
    """Process-pool initializer: own process group, die with the parent, numba threads."""
    global _PARENT_PID
    _PARENT_PID = parent_pid
    try:
        os.setpgid(0, 0)
    except OSError:
        pass
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            signal.signal(_PARENT_DEATH_SIGNAL, _on_parent_death)
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(_PARENT_DEATH_SIGNAL), 0, 0, 0)  # PR_SET_PDEATHSIG
        except Exception:  # noqa: BLE001
            pass
        if os.getppid() != parent_pid:  # the parent died before prctl
            os._exit(1)
    if threads:
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[var] = str(threads)
        try:
            import numba

            numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
        except Exception:  # noqa: BLE001
            pass


class LocalExecutor:
    """Points in a pool of local worker processes (see the module docstring)."""

    def __init__(self, workers: int = 0, threads: int | None = None, retries: int = 2, start_method: str = "spawn",
                 log=None):
        self.workers = workers
        self.threads = threads
        self.retries = retries
        self.start_method = start_method
        self.log = log or (lambda m: print(m, file=sys.stderr, flush=True))

    def run(self, tasks: list[dict], on_result: RecordCallback) -> None:
        import multiprocessing
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
        from concurrent.futures.process import BrokenProcessPool

        pending = {t["index"]: t for t in tasks}
        ctx = multiprocessing.get_context(self.start_method)
        breaks = 0
        while pending:
            n = min(self.workers or host_cores(), len(pending))
            threads = self.threads or max(1, host_cores() // n)
            pool = ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_init_worker,
                                       initargs=(os.getpid(), threads))
            futs = {pool.submit(run_point, t): i for i, t in sorted(pending.items())}
            broken = False
            try:
                remaining = set(futs)
                while remaining:
                    done, remaining = wait(remaining, return_when=FIRST_COMPLETED)
                    for f in sorted(done, key=lambda f: futs[f]):
                        i = futs[f]
                        try:
                            rec = f.result()
                        except BrokenProcessPool:
                            broken = True
                            continue
                        except Exception as e:  # noqa: BLE001 - e.g. an unpicklable result
                            rec = _error_record(pending[i], f"{type(e).__name__}: {e}")
                        pending.pop(i, None)
                        on_result(rec)
            except KeyboardInterrupt:
                self.log("dynfrac: sweep interrupted: stopping the running points at their next tick "
                         "(interrupt again to give up at once)")
                for f in futs:
                    f.cancel()
                for p in list(getattr(pool, "_processes", {}).values()):
                    try:
                        os.kill(p.pid, signal.SIGINT)
                    except (OSError, AttributeError):
                        pass
                for f in futs:
                    if f.cancelled():
                        continue
                    try:
                        rec = f.result()
                    except BaseException:  # noqa: BLE001 - a worker aborted by a second signal
                        continue
                    if rec.get("outcome") == "cancelled":
                        continue
                    if futs[f] in pending:
                        pending.pop(futs[f])
                        on_result(rec)
                pool.shutdown(wait=True, cancel_futures=True)
                raise
            pool.shutdown(wait=True, cancel_futures=True)
            if broken and pending:
                breaks += 1
                if breaks > self.retries:
                    for i in sorted(pending):
                        on_result(_error_record(pending[i], f"worker process died {breaks} times (out of memory, "
                                                            "killed, or a script without the if __name__ == "
                                                            "'__main__' guard that spawn needs?); point not completed"))
                    return
                self.log(f"dynfrac: sweep: a worker process died; restarting the pool for {len(pending)} "
                         f"point(s) (they resume from their checkpoints)")


# --------------------------------------------------------------------------- dask
def _worker_cores() -> int:
    return host_cores()


class DaskExecutor:
    """Points as tasks on a Dask distributed cluster (see the module docstring)."""

    def __init__(self, address: str | None = None, client=None, workers: int = 0, threads: int | None = None,
                 retries: int = 2, log=None):
        self.address = address
        self.client = client
        self.workers = workers
        self.threads = threads
        self.retries = retries
        self.log = log or (lambda m: print(m, file=sys.stderr, flush=True))

    def _connect(self):
        try:
            from distributed import Client, LocalCluster
        except ImportError as e:
            raise SweepError("dask", f"the Dask executor needs dask.distributed ({e}); "
                                     "install dynfrac[dask]") from None
        if self.client is not None:
            return self.client, None
        if self.address:
            try:
                return Client(self.address, timeout="30s"), None
            except (OSError, TimeoutError, ValueError) as e:
                raise SweepError("dask", f"cannot connect to the Dask scheduler at {self.address!r}: {e}") from None
        n = self.workers or host_cores()
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
        return Client(cluster), cluster

    def run(self, tasks: list[dict], on_result: RecordCallback) -> None:
        import uuid

        from distributed import as_completed

        client, cluster = self._connect()
        owned = client is not self.client
        try:
            by_worker = {}
            if not self.threads:
                try:
                    info = client.scheduler_info(n_workers=-1)["workers"]
                except TypeError:  # older distributed
                    info = client.scheduler_info()["workers"]
                try:
                    cores = client.run(_worker_cores)
                except Exception:  # noqa: BLE001
                    cores = {}
                per_host: dict[str, int] = {}
                for addr, w in info.items():
                    per_host[w.get("host", addr)] = per_host.get(w.get("host", addr), 0) + int(w.get("nthreads", 1))
                for addr, w in info.items():
                    c = cores.get(addr)
                    if c:
                        by_worker[addr] = max(1, c // max(1, per_host[w.get("host", addr)]))
            tag = uuid.uuid4().hex[:8]
            futs = {}
            for t in tasks:
                t = dict(t, threads_by_worker=by_worker) if by_worker else t
                f = client.submit(run_point, t, key=f"dynfrac-point-{t['index']}-{tag}", pure=False,
                                  retries=self.retries)
                futs[f] = t
            try:
                for f in as_completed(list(futs)):
                    t = futs[f]
                    try:
                        rec = f.result()
                    except Exception as e:  # noqa: BLE001 - KilledWorker, a task error after its retries
                        rec = _error_record(t, f"{type(e).__name__}: {e}")
                    on_result(rec)
            except KeyboardInterrupt:
                self.log("dynfrac: sweep interrupted: cancelling the Dask tasks (points resume from their "
                         "checkpoints on the next run)")
                client.cancel(list(futs))
                raise
        finally:
            if owned:
                client.close()
            if cluster is not None:
                cluster.close()


# --------------------------------------------------------------------------- serial
class SerialExecutor:
    """Points in this process, one after another."""

    def __init__(self, threads: int | None = None, log=None):
        self.threads = threads

    def run(self, tasks: list[dict], on_result: RecordCallback) -> None:
        for t in tasks:
            t = dict(t, threads=self.threads or t.get("threads"))
            rec = run_point(t)
            on_result(rec)
            if rec.get("status") == "interrupted":  # Ctrl-C stopped the run in this process: stop the sweep
                raise KeyboardInterrupt


def make_executor(kind: str, *, workers: int = 0, threads: int | None = None, retries: int = 2,
                  dask_address: str | None = None, client=None, log=None):
    """The executor named ``kind`` ("local", "dask", "serial")."""
    if kind == "local":
        return LocalExecutor(workers=workers, threads=threads, retries=retries, log=log)
    if kind == "dask":
        return DaskExecutor(address=dask_address, client=client, workers=workers, threads=threads, retries=retries,
                            log=log)
    if kind == "serial":
        return SerialExecutor(threads=threads, log=log)
    raise ValueError(f"unknown executor {kind!r}")
