"""Fault injection for the reliability tests (tests/faults): ``$DYNFRAC_FAULT = "NAME:N"``.

Test machinery, never armed in production. ``Simulation.run`` calls :func:`install` only when
``$DYNFRAC_FAULT`` is set and non-empty (the tests set it in the environment of the ``dynfrac``
processes they spawn, see tests/faults/faultkit.py); :class:`Faults` then acts through the run loop's
neutral hooks (``dynfrac.simulation.RunHooks``: ``before_checkpoint``, ``after_step``, ``before_row``,
``on_end``) and through ``dynfrac.io.atomic.fault_hook`` for the crash windows inside the io layer.

Counts are per ``run()`` call (a resumed run counts afresh). NAME:

  kill-before-checkpoint:N  SIGKILL at the N-th checkpoint, after its tick's row and snapshot are written
  kill-during-checkpoint:N  SIGKILL with the N-th checkpoint complete and fsync'ed under its temporary
                            name, before the rename
  kill-during-fields:N      SIGKILL with the N-th field snapshot's data written but not committed
  kill-during-timeseries:N  SIGKILL after writing half of the N-th time-series row
  kill-during-summary:N     SIGKILL with summary.json written under its temporary name, before the rename
  nan-at-step:S             set v_x of the centre node to NaN at the first tick ending at step ≥ S
  raise-after-step:S        raise a RuntimeError after the first tick ending at step ≥ S (a failing diagnostic
                            or output stage: the state is whole)
  enospc-after-bytes:B[:P]  writes under the run directory (to paths containing P, if given) fail with
                            ENOSPC once B bytes were written (stands in for a full disk where a small
                            filesystem cannot be mounted)

A malformed value is logged (one line) and ignored.
"""
from __future__ import annotations

import errno
import os
import signal
from pathlib import Path

import numpy as np

FAULT_ENV = "DYNFRAC_FAULT"


def install(sim) -> "Faults":
    """Arm the faults of ``$DYNFRAC_FAULT`` for one ``sim.run()`` and add them to ``sim.hooks``
    (``Simulation.run`` removes them again when the run ends; ``on_end`` disarms)."""
    faults = Faults(os.environ.get(FAULT_ENV), sim.rundir.path if sim.rundir else None, sim.log)
    sim.hooks.add(faults)
    return faults


class Faults:
    """The armed fault of one run (see the module docstring); inert when ``spec`` is empty or malformed."""

    KILLS = ("kill-before-checkpoint", "kill-during-checkpoint", "kill-during-fields", "kill-during-timeseries",
             "kill-during-summary")

    def __init__(self, spec: str | None, root: Path | None, log):
        self.name, self.n, self.count, self._undo = None, 0, 0, []
        if not spec:
            return
        name, _, n = spec.partition(":")
        n, _, where = n.partition(":") if name == "enospc-after-bytes" else (n, "", "")
        if name not in (*self.KILLS, "nan-at-step", "raise-after-step", "enospc-after-bytes") or not n.strip().isdigit():
            log(f"{FAULT_ENV}={spec!r} ignored: expected NAME:N with NAME one of "
                f"{', '.join((*self.KILLS, 'nan-at-step', 'raise-after-step', 'enospc-after-bytes'))}")
            return
        self.name, self.n = name, int(n)
        log(f"fault injection armed: {spec}")
        from ..io import atomic

        if name in ("kill-during-checkpoint", "kill-during-fields", "kill-during-summary"):
            point, match = {"kill-during-checkpoint": ("rename", lambda p: p.name.startswith("ckpt_")),
                            "kill-during-fields": ("fields-commit", lambda p: True),
                            "kill-during-summary": ("rename", lambda p: p.name == "summary.json")}[name]
            atomic.fault_hook = lambda pt, path: self.hit(name) if pt == point and match(path) else None
            self._undo.append(lambda: setattr(atomic, "fault_hook", None))
        elif name == "enospc-after-bytes" and root is not None:
            self._full_disk(Path(root).resolve(), self.n, where)

    def hit(self, name: str) -> None:
        """Count an occurrence of ``name``; SIGKILL this process at the N-th one of the armed kill."""
        if name == self.name:
            self.count += 1
            if self.count == self.n and name in self.KILLS:
                os.kill(os.getpid(), signal.SIGKILL)

    # ------------------------------------------------------------------ the run loop's hooks
    def before_checkpoint(self, sim, state) -> None:
        self.hit("kill-before-checkpoint")

    def before_row(self, sim, row: dict) -> None:
        if self.name == "kill-during-timeseries" and self.count + 1 == self.n:
            from ..io.timeseries import format_value

            line = ",".join(format_value(row.get(c)) for c in sim.columns)
            with open(sim.rundir.timeseries, "a", encoding="utf-8") as f:
                f.write(line[: len(line) // 2])
        self.hit("kill-during-timeseries")

    def after_step(self, sim, state) -> None:
        if self.name == "nan-at-step" and self.count == 0 and state.step >= self.n:
            self.count = 1
            state.vx[state.vx.shape[0] // 2, state.vx.shape[1] // 2] = np.nan
        if self.name == "raise-after-step" and self.count == 0 and state.step >= self.n:
            self.count = 1
            raise RuntimeError(f"injected fault after step {state.step}")

    def on_end(self, sim) -> None:
        self.disarm()

    # ------------------------------------------------------------------ a full disk
    def _full_disk(self, root: Path, budget: int, where: str) -> None:
        import builtins
        import io

        left = [budget]
        real_open = io.open

        class Full:  # a file object whose writes run out of space
            def __init__(self, f):
                self._f = f

            def write(self, data):
                size = len(data.encode() if isinstance(data, str) else memoryview(data).cast("B"))
                if size > left[0]:
                    self._f.write(data[: left[0]] if isinstance(data, str) else memoryview(data).cast("B")[: left[0]])
                    left[0] = 0
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                left[0] -= size
                return self._f.write(data)

            def __getattr__(self, attr):
                return getattr(self._f, attr)

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                return self._f.__exit__(*exc)

        def fake_open(file, mode="r", *args, **kw):
            f = real_open(file, mode, *args, **kw)
            if not any(c in mode for c in "wax+"):
                return f
            target = os.readlink(f"/proc/self/fd/{file}") if isinstance(file, int) else os.path.abspath(file)
            return Full(f) if Path(target).is_relative_to(root) and where in str(target) else f

        builtins.open = io.open = fake_open

        def undo():
            builtins.open = io.open = real_open

        self._undo.append(undo)

    def disarm(self) -> None:
        for undo in self._undo:
            undo()
        self._undo = []
