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


def check_backend(backend: str) -> None:
    """Raise BackendUnavailable (one line) if ``backend`` cannot run here; ValueError if unknown."""
    if backend not in BACKENDS:
        raise ValueError(f"run.backend: must be one of {list(BACKENDS)}, got {backend!r}")
    if backend == "cuda":
        try:
            from numba import cuda
        except ImportError as exc:
            raise BackendUnavailable("backend 'cuda' needs numba-cuda: pip install 'dynfrac[cuda]'") from exc
        try:
            ok = cuda.is_available()
        except Exception:  # noqa: BLE001 - any driver failure means unavailable
            ok = False
        if not ok:
            raise BackendUnavailable("backend 'cuda': no CUDA GPU or driver found on this machine "
                                     "(use --backend cpu)")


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


__all__ = ["BACKENDS", "BackendUnavailable", "check_backend", "Boundaries", "FIELDS", "FIXED", "Grid", "MIRROR", "State",
           "StepConstants", "make_stepper"]
