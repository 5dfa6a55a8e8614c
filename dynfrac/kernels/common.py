"""Grid, state and boundary conditions shared by every backend.

Arrays are indexed ``[j, i]`` with j along y (rows, ``ny``) and i along x
(columns, ``nx``); node (j, i) sits at (x, y) = (i Δ, j Δ) relative to the
lower-left node. Element (j, i) is the cell with corners (j, i), (j, i+1),
(j+1, i), (j+1, i+1) — the paper's (p+½, q+½).

Boundary conditions: the bottom and top rows are always *fixed* (grips: u
held, v = 0, φ held). The left and right columns are each either
``"fixed"`` (same) or ``"mirror"`` (∂_x = 0 for φ, u, v: the column is a copy
of its interior neighbour after every update).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FIXED = 0
MIRROR = 1
_BC_CODES = {"fixed": FIXED, "mirror": MIRROR}

FIELDS = ("phi", "ux", "uy", "vx", "vy", "ax", "ay")

#: φ within this of 1 counts as intact when the rows to sub-step are chosen (``reference.phi_band``)
PHI_BAND_TOL = 1e-4


def band_from_row_minima(rmin) -> tuple[int, int] | None:
    """The sub-stepped node rows [ja, jb) from the per-row minima of φ: every interior row within one row
    of a row whose minimum is below 1 − PHI_BAND_TOL (one enclosing range); None when there is none.
    (The same rule in every backend: ``reference.phi_band``, the ``cpu`` sweep's ``_band_rows``, the ``cuda`` kernel
    ``find_band``.)"""
    damaged = np.flatnonzero(np.asarray(rmin) < 1.0 - PHI_BAND_TOL)
    if damaged.size == 0:
        return None
    ny = len(rmin)
    ja, jb = max(1, int(damaged[0]) - 1), min(ny - 1, int(damaged[-1]) + 2)
    return (ja, jb) if ja < jb else None


@dataclass(frozen=True)
class Grid:
    """A uniform square grid: ``nx`` × ``ny`` nodes of spacing ``spacing`` (ξ)."""

    nx: int
    ny: int
    spacing: float = 0.2

    def __post_init__(self):
        if self.nx < 3 or self.ny < 3:
            raise ValueError(f"grid: need at least 3 × 3 nodes, got {self.nx} × {self.ny}")

    @property
    def shape(self) -> tuple[int, int]:
        return (self.ny, self.nx)

    @property
    def nodes(self) -> int:
        return self.nx * self.ny

    @property
    def width(self) -> float:
        return (self.nx - 1) * self.spacing

    @property
    def height(self) -> float:
        return (self.ny - 1) * self.spacing


@dataclass(frozen=True)
class Boundaries:
    """Left/right column rules, ``"fixed"`` or ``"mirror"`` (rows are always fixed)."""

    left: str = "fixed"
    right: str = "fixed"

    def __post_init__(self):
        for side in ("left", "right"):
            v = getattr(self, side)
            if v not in _BC_CODES:
                raise ValueError(f"boundaries.{side}: must be 'fixed' or 'mirror', got {v!r}")

    @property
    def codes(self) -> tuple[int, int]:
        return _BC_CODES[self.left], _BC_CODES[self.right]


@dataclass
class State:
    """The evolving fields, each of shape (ny, nx).

    phi: phase field; ux, uy: displacement (ξ); vx, vy: velocity (c_s);
    ax, ay: the previous step's acceleration a_{n−1} (needed by Beeman).
    step: steps taken; dissipated: phase-field dissipation Σ 2D Δt so far (μξ²
    per unit thickness).
    """

    phi: np.ndarray
    ux: np.ndarray
    uy: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    step: int = 0
    dissipated: float = 0.0
    extra: dict = field(default_factory=dict)

    @classmethod
    def zeros(cls, grid: Grid, dtype=np.float64) -> "State":
        z = lambda: np.zeros(grid.shape, dtype=dtype)  # noqa: E731
        return cls(np.ones(grid.shape, dtype=dtype), z(), z(), z(), z(), z(), z())

    @property
    def dtype(self):
        return self.phi.dtype

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in FIELDS}

    def copy(self) -> "State":
        return State(
            *(getattr(self, k).copy() for k in FIELDS),
            step=self.step,
            dissipated=self.dissipated,
            extra=dict(self.extra),
        )

    def is_finite(self) -> bool:
        return all(np.isfinite(getattr(self, k)).all() for k in FIELDS)


@dataclass(frozen=True)
class Clock:
    """The run's clock: t = step · Δt (ξ/c_s), the one place that formula is written.

    Why a clock of Δt alone, the step read from the state: the step count already has one owner,
    ``State.step`` — the steppers advance it and checkpoints store it (their format is unchanged) — so a
    clock that kept its own step would be a second counter to keep in sync (and to get wrong on resume).
    Why not ``State.t``: a State is also made and stepped without a run (the kernel tests, the relaxation,
    a checkpoint being read), where no Δt belongs to it, and Δt is the configuration's (``time.dt``),
    handed to the stepper, not a field of the state. And t is never accumulated (t += Δt would drift in
    the last bits): ``at(step)`` is the exact product, so a run resumed at step n has the same t, bit for
    bit, as the uninterrupted one.

    ``Simulation.clock`` is the run's; ``clock.now(state)`` its current time, ``clock.at(step)`` the time
    of any step (schedules: the previous tick, a snapshot's due time), ``clock.span(n)`` the duration of
    n steps.
    """

    dt: float

    def at(self, step: int) -> float:
        """t of step ``step``: step · Δt."""
        return step * self.dt

    def now(self, state: "State") -> float:
        """t of ``state`` (at its ``step``)."""
        return state.step * self.dt

    def span(self, nsteps) -> float:
        """The duration of ``nsteps`` steps: nsteps · Δt (also for a rate in steps per unit wall time)."""
        return nsteps * self.dt


@dataclass(frozen=True)
class StepConstants:
    """Scalars of one step, all dimensionless (see dynfrac.model.parameters)."""

    dt: float
    spacing: float
    kappa: float
    chi: float
    e_c: float
    g_delta: float
    j_min: float

    @classmethod
    def from_params(cls, params, spacing: float, dt: float) -> "StepConstants":
        return cls(dt, spacing, params.kappa, params.chi, params.ec, params.g_delta, params.j_min)

    def array(self, boundaries: "Boundaries") -> np.ndarray:
        """The step's scalars as the one float64 array the cpu and cuda kernels take, in ``CONSTANTS`` order
        (left/right: 1.0 = mirror, 0.0 = fixed)."""
        left, right = boundaries.codes
        return np.array([self.dt, self.spacing, self.kappa, self.chi, self.e_c, self.g_delta, self.j_min,
                         float(left == MIRROR), float(right == MIRROR)], dtype=np.float64)


#: the order of ``StepConstants.array`` (what the kernels read as ``cst[0]`` … ``cst[8]``)
CONSTANTS = ("dt", "spacing", "kappa", "chi", "e_c", "g_delta", "j_min", "left", "right")


class StepperBase:
    """What every backend's stepper does on construction (the one place the time step is checked):

    - ``check_stability``: ``params.check_time_step(dt, Δ, phi_substeps)`` (the same limits the configuration
      applies at load; a run passes False, having checked them there with the grips' strain);
    - ``params``, ``grid``, ``dt`` (ξ/c_s), ``phi_substeps``, ``boundaries`` (default: mirror/fixed as
      ``Boundaries()``), ``const`` (``StepConstants``).

    Subclasses add their buffers and ``step(state, nsteps)`` / the ``damping`` property.
    """

    name = "?"

    def _init_common(self, params, grid: "Grid", dt: float, boundaries: "Boundaries | None",
                     check_stability: bool, phi_substeps: int) -> None:
        if check_stability:
            params.check_time_step(dt, grid.spacing, phi_substeps=phi_substeps)
        self.params, self.grid, self.dt = params, grid, float(dt)
        self.phi_substeps = int(phi_substeps)
        self.boundaries = boundaries or Boundaries()
        self.const = StepConstants.from_params(params, grid.spacing, dt)
