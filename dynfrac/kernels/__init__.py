"""The step on a grid, one implementation per backend behind one interface.

``make_stepper(backend, params, grid, dt, boundaries, damping)`` returns an
object with ``step(state, nsteps)``. The backends are registered here, once
(``REGISTRY``: name → stepper factory, availability check, one-line
description); everything else that names them — ``BACKENDS``, the CLI's
``--backend`` choices, ``dynfrac info`` — reads this registry:

  "cpu"        fused Numba kernels (the default)
  "reference"  the paper's scheme in vectorised NumPy
  "cuda"       numba-cuda on an NVIDIA GPU, where available

A run's backend comes from its configuration only (``run.backend``; the CLI's
``--backend B`` is ``--set run.backend=B``), so ``config.toml`` always says
what ran.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .common import FIELDS, FIXED, MIRROR, Boundaries, Clock, Grid, State, StepConstants


class BackendUnavailable(RuntimeError):
    """The requested backend cannot run on this machine."""


@dataclass(frozen=True)
class Backend:
    """One registered backend.

    name: what ``run.backend`` says; description: one line (``dynfrac info``, docs);
    factory(params, grid, dt, boundaries, damping, **kw): the stepper (imports its module on first use);
    check(): raise BackendUnavailable (one line) when it cannot run on this machine.
    """

    name: str
    description: str
    factory: Callable
    check: Callable[[], None]


def _always() -> None:
    return None


def _check_cuda() -> None:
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


def _cpu(params, grid, dt, boundaries, damping, **kw):
    if params.mass == "element":  # its own passes (dynfrac.kernels.cpu_element)
        from .cpu_element import CpuElementStepper

        return CpuElementStepper(params, grid, dt, boundaries, damping, **kw)
    from .cpu import CpuStepper

    return CpuStepper(params, grid, dt, boundaries, damping, **kw)


def _reference(params, grid, dt, boundaries, damping, **kw):
    from .reference import ReferenceStepper

    return ReferenceStepper(params, grid, dt, boundaries, damping, **kw)


def _cuda(params, grid, dt, boundaries, damping, **kw):
    try:
        from .cuda import CudaStepper
        if params.mass == "element":  # its own kernels (dynfrac.kernels.cuda_element)
            from .cuda_element import CudaElementStepper as CudaStepper  # noqa: F811
    except ImportError as exc:  # pragma: no cover - depends on the machine
        raise BackendUnavailable(f"backend 'cuda' is unavailable: {exc}") from exc
    return CudaStepper(params, grid, dt, boundaries, damping, **kw)


#: the backends, by name, in the order they are listed (the first is the default of ``run.backend``)
REGISTRY: dict[str, Backend] = {b.name: b for b in (
    Backend("cpu", "fused Numba kernels (default)", _cpu, _always),
    Backend("reference", "the paper's scheme in vectorised NumPy", _reference, _always),
    Backend("cuda", "numba-cuda on an NVIDIA GPU", _cuda, _check_cuda),
)}
BACKENDS = tuple(REGISTRY)


def get_backend(backend: str) -> Backend:
    """The registered backend ``backend``; ValueError (naming ``run.backend``) if unknown."""
    try:
        return REGISTRY[backend]
    except (KeyError, TypeError):
        raise ValueError(f"run.backend: must be one of {list(BACKENDS)}, got {backend!r}") from None


def check_backend(backend: str) -> None:
    """Raise BackendUnavailable (one line) if ``backend`` cannot run here; ValueError if unknown."""
    get_backend(backend).check()


def make_stepper(backend: str, params, grid: Grid, dt: float, boundaries: Boundaries | None = None,
                 damping=None, **kw):
    return get_backend(backend).factory(params, grid, dt, boundaries, damping, **kw)


__all__ = ["BACKENDS", "REGISTRY", "Backend", "BackendUnavailable", "check_backend", "get_backend", "Boundaries",
           "Clock", "FIELDS", "FIXED", "Grid", "MIRROR", "State", "StepConstants", "make_stepper"]
