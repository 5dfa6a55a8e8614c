"""The step on a grid, one implementation per backend behind one interface.

``make_stepper(backend, params, grid, dt, boundaries, damping)`` returns an
object with ``step(state, nsteps)``; backends: ``"cpu"`` (Numba, default),
``"reference"`` (NumPy), ``"cuda"`` (numba-cuda, where available).
"""
from __future__ import annotations

from .common import FIELDS, FIXED, MIRROR, Boundaries, Grid, State, StepConstants

BACKENDS = ("cpu", "reference", "cuda")


class BackendUnavailable(RuntimeError):
    """The requested backend cannot run on this machine."""


def make_stepper(backend: str, params, grid: Grid, dt: float, boundaries: Boundaries | None = None,
                 damping=None, **kw):
    if backend == "cpu":
        from .cpu import CpuStepper

        return CpuStepper(params, grid, dt, boundaries, damping, **kw)
    if backend == "reference":
        from .reference import ReferenceStepper

        return ReferenceStepper(params, grid, dt, boundaries, damping, **kw)
    if backend == "cuda":
        try:
            from .cuda import CudaStepper
        except ImportError as exc:  # pragma: no cover - depends on the machine
            raise BackendUnavailable(f"backend 'cuda' is unavailable: {exc}") from exc
        return CudaStepper(params, grid, dt, boundaries, damping, **kw)
    raise ValueError(f"run.backend: must be one of {list(BACKENDS)}, got {backend!r}")


__all__ = ["BACKENDS", "BackendUnavailable", "Boundaries", "FIELDS", "FIXED", "Grid", "MIRROR", "State",
           "StepConstants", "make_stepper"]
