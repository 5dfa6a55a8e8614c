"""The setup base class: what every setup shares, and the hooks each one fills in.

A *setup* is the geometry, loading, initial state and run-time rules of one kind of run
(``setup.kind`` in the configuration). The run loop (``dynfrac.simulation``), the analysis
(``dynfrac.analysis``) and the diagnostics read a setup only through the attributes and methods of
:class:`Setup`; none of them asks which setup it holds.

Shared by every setup (implemented here):

- the grid: strip of height H and width W (ξ), spacing Δ; rows j = 0 … ny−1 with y = 0 on the centre
  row (ny is odd, ``y0 = −H/2``), columns i = 0 … nx−1 at x = x0 + iΔ (``x_of``; x0 is the lab-frame x
  of column 0, ``state.extra['x0']``, 0 at the start);
- the loading: grips u_y(±H/2) = ±δ_y, u_x(±H/2) = 0, δ_y from 𝒲/Γ0 with 𝒲 = H e(2δ_y/H) unless given;
  ``strain`` = 2δ_y/H, ``W`` = 𝒲 (μ ξ);
- the far field (``far_field``): the intact, uniformly strained column at rest;
- the initial state (``initial_state``): the seed's φ (hook ``initial_phi``), u_x = 0, u_y = strain·y,
  relaxed to ∇·P = 0 with φ fixed (float64 Newton solve with ``relax_boundaries``), plus the
  symmetry-breaking noise on interior nodes;
- the Kelvin damping η(x) (``damping_profile``) from the setup's ``DampingBands``;
- the end of the run when the crack comes within ``end_margin`` ξ of the right edge (``crack_at_end``;
  never with a treadmill, which keeps the tip in the box);
- ``describe()``, the setup's entry of summary.json.

Required of a subclass (abstract; the class refuses to be instantiated without them):

- ``name`` (str, a class attribute): the ``setup.kind`` it is built for;
- ``boundaries`` (``Boundaries``, a class attribute): left/right column rules during the run;
- ``default_crack_length()`` → float (ξ): ``crack_length`` when the configuration leaves it unset;
- ``initial_phi()`` → ndarray (ny, nx) float64 in [0, 1]: φ of the seed crack before relaxation;
- ``seed_tip_x`` → float (ξ, initial frame x0 = 0): where the seed's φ = 0 core ends on the +x side
  (its φ = ½ contour lies ``crack_width`` farther); ``seed_end`` adds 2·crack_width to it;
- ``crack_anchor`` → ``"left"`` or (j, i): the ``anchor`` of ``diagnostics.tip.crack_mask`` that picks
  the crack's own φ < ½ region (the strip's runs in from the left edge; the centred seed holds its centre node).

Configuration rules (class attributes, defaults here; ``dynfrac.config`` validates ``[setup]`` with them):
``has_treadmill``, ``default_crack_fraction``, ``max_crack_fraction``, ``seed_description``,
``free_run_length``.

Optional (defaults here): ``treadmill`` (False) and ``treadmill_shift`` (no shift), ``extra_columns`` (none)
and ``observe`` (no extra measurements), ``measures_gamma`` (False), ``symmetric_about_centre`` (False) and
``analysis_window`` (the whole grid; the right half when symmetric), ``odd_width`` (nx as it comes),
``make_damping`` (the configured bands as they are), ``options_from_config`` (no keywords of its own
from the configuration), ``relaxed_extra`` and ``fix_noisy_columns`` (the
initial-state details), ``describe_extra``.
"""
from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from ..kernels.common import Boundaries, Grid, State
from ..model import ModelParameters, delta_y_from_load, uniaxial_energy_density
from .relax import RelaxationReport, relax


def nodes_for(length: float, spacing: float, odd: bool = False) -> int:
    n = int(round(length / spacing)) + 1
    if odd and n % 2 == 0:
        n += 1
    return n


def crack_profile(d: np.ndarray, half_width: float) -> np.ndarray:
    """φ as a function of the distance d (ξ) to the crack line: ½(1 + tanh(2(d − w))) with φ = 0 at d ≤ w/2."""
    phi = 0.5 * (1.0 + np.tanh(2.0 * (d - half_width)))
    phi[d <= 0.5 * half_width] = 0.0
    return np.minimum(phi, 1.0)


def damping_ramp(dist: np.ndarray, width: float) -> np.ndarray:
    """0 outside the band, rising smoothly (quadratically) to 1 at its outer edge; dist ≥ 0 is the depth into it."""
    if width <= 0:
        return np.zeros_like(dist)
    s = np.clip(dist / width, 0.0, 1.0)
    return s * s


@dataclass
class DampingBands:
    """Kelvin damping η(x) (units ξ c_s): edge bands and a zone behind the tip."""

    eta: float = 0.05
    left_width: float = 10.0
    right_width: float = 5.0
    behind_tip: float = 20.0
    behind_ramp: float = 10.0

    def profile(self, x: np.ndarray, x_tip: float | None) -> np.ndarray:
        xl, xr = x[0], x[-1]
        prof = np.maximum(damping_ramp(self.left_width - (x - xl), self.left_width),
                          damping_ramp(self.right_width - (xr - x), self.right_width))
        if self.behind_tip > 0 and x_tip is not None and np.isfinite(x_tip):
            prof = np.maximum(prof, damping_ramp((x_tip - self.behind_tip) - x, self.behind_ramp))
        return self.eta * prof


class Setup(abc.ABC):
    """Geometry, loading, initial state and run-time rules of one kind of run (see the module docstring).

    Attributes set by the constructor: ``params``, ``grid`` (``Grid``), ``height`` H (ξ), ``delta_y`` δ_y (ξ),
    ``strain`` 2δ_y/H, ``W`` 𝒲 (μ ξ), ``y`` (ny,) row coordinates (ξ), ``y0`` = y[0], ``centre_col``
    (nx−1)//2, ``crack_length`` and ``crack_width`` (ξ), ``damping_bands``, ``noise`` (ξ), ``seed``,
    ``relax_tol``, ``relax_max_iter``, ``relax_boundaries`` (mirror both sides: ∂_x u = 0 in the relaxation).
    """

    # -- class-level answers (callers read these instead of asking which setup they hold) ------------
    #: the setup moves its window with the tip (``treadmill_shift`` may drop columns)
    treadmill: bool = False
    #: the crack grows both ways from the centre column, mirror-symmetric up to the noise; the
    #: measurements (tip, split) are of the right-hand (+x) half
    symmetric_about_centre: bool = False
    #: names of the setup's own time-series columns, filled each tick by ``observe``
    extra_columns: tuple[str, ...] | list[str] = ()
    #: the time series holds the J-integral / Γ columns that ``diagnostics.gamma.gamma_measurements`` reads
    measures_gamma: bool = False
    #: make nx odd (so that the strip centre is a node column)
    odd_width: bool = False
    #: ξ: the run ends when a crack without treadmill is this close to the right edge (``crack_at_end``)
    end_margin: float = 5.0

    # -- configuration rules (``dynfrac.config`` reads them from the class, before any setup is built) -----
    #: the setup can run a treadmill: ``setup.treadmill`` defaults to this, and true is refused where it is False
    has_treadmill: bool = False
    #: ``setup.crack_length`` defaults to this × grid.width (as ``default_crack_length``) …
    default_crack_fraction: float = 0.5
    #: … and must be < this × grid.width
    max_crack_fraction: float = 1.0
    #: how the configuration's messages name the setup ("… for the strip")
    seed_description: str = "this setup"

    @classmethod
    def free_run_length(cls, width: float, crack_length: float) -> float:
        """ξ a tip can run without a treadmill, from a seed of ``crack_length`` in a box of ``width``, before
        ``crack_at_end`` stops the run (``end_margin`` short of the right edge): the configuration's rough
        guide to the expected run time (``Config.expected_run_time``)."""
        return width - cls.end_margin - crack_length

    def __init__(self, params: ModelParameters, height: float, width: float, spacing: float = 0.2, *,
                 w_over_gamma0: float | None = 2.0, delta_y: float | None = None,
                 crack_length: float | None = None, crack_width: float = 1.0,
                 damping: DampingBands | None = None, noise: float = 1e-6, seed: int = 0,
                 relax_tol: float = 1e-8, relax_max_iter: int = 50):
        self.params = params
        self.grid = Grid(nodes_for(width, spacing, odd=self.odd_width), nodes_for(height, spacing, odd=True), spacing)
        self.height = self.grid.height
        if delta_y is None:
            delta_y = delta_y_from_load(params, self.height, w_over_gamma0)
        self.delta_y = float(delta_y)
        self.strain = 2.0 * self.delta_y / self.height
        self.W = self.height * uniaxial_energy_density(params.physics.energy, self.strain, params.j_min)
        self.y = (np.arange(self.grid.ny) - (self.grid.ny - 1) // 2) * spacing
        self.y0 = float(self.y[0])
        self.centre_col = (self.grid.nx - 1) // 2
        self.crack_length = self.default_crack_length() if crack_length is None else float(crack_length)
        self.crack_width = float(crack_width)
        self.damping_bands = self.make_damping(damping or DampingBands())
        self.noise, self.seed = float(noise), int(seed)
        self.relax_tol, self.relax_max_iter = float(relax_tol), int(relax_max_iter)
        self.relax_boundaries = Boundaries(left="mirror", right="mirror")

    @classmethod
    def options_from_config(cls, cfg) -> dict:
        """The subclass's own constructor keywords from a validated ``Config`` (``build_setup``); none here."""
        return {}

    # -- required hooks --------------------------------------------------------
    @property
    @abc.abstractmethod
    def name(self) -> str:
        """The ``setup.kind`` this class is built for (a class attribute in a subclass)."""

    @property
    @abc.abstractmethod
    def boundaries(self) -> Boundaries:
        """Left/right column rules during the run (a class attribute in a subclass)."""

    @abc.abstractmethod
    def default_crack_length(self) -> float:
        """``crack_length`` (ξ) when the configuration leaves it unset; ``self.grid`` is already built."""

    @abc.abstractmethod
    def initial_phi(self) -> np.ndarray:
        """φ (ny, nx) float64 in [0, 1] of the seed crack, before the relaxation (x0 = 0)."""

    @property
    @abc.abstractmethod
    def seed_tip_x(self) -> float:
        """x (ξ, initial frame) where the seed's φ = 0 core ends on the +x side."""

    @property
    @abc.abstractmethod
    def crack_anchor(self) -> object:
        """``anchor`` of ``diagnostics.tip.crack_mask``: "left" or a (j, i) node of the crack."""

    # -- coordinates -------------------------------------------------------
    def x_of(self, x0: float = 0.0) -> np.ndarray:
        """x (ξ) of the nx columns when column 0 is at ``x0``."""
        return x0 + np.arange(self.grid.nx) * self.grid.spacing

    @property
    def w_over_gamma0(self) -> float:
        return self.W / self.params.Gamma0

    @property
    def seed_end(self) -> float:
        """x (ξ, initial frame) past which φ is free of the seed's frozen profile: ``seed_tip_x`` + 2·crack_width."""
        return self.seed_tip_x + 2.0 * self.crack_width

    def analysis_window(self, phi: np.ndarray, x0: float) -> tuple[np.ndarray, float]:
        """The part of a φ snapshot (ny, nx; column 0 at ``x0``) where the crack's branches are measured,
        and the x of its first column: the whole grid, or (``symmetric_about_centre``) the columns from
        ``centre_col`` on (branches run in +x)."""
        if not self.symmetric_about_centre:
            return phi, x0
        i_c = int(self.centre_col)
        return phi[:, i_c:], x0 + i_c * self.grid.spacing

    # -- initial state -------------------------------------------------------
    def params_stress_scale(self) -> float:
        """|P_yy| of the far-field uniaxial state (μ)."""
        return self.params.physics.energy.stress.py_func(1.0, 0.0, 0.0, 1.0 + self.strain, self.params.j_min)[3]

    def far_field(self, state: State | None = None) -> dict[str, np.ndarray]:
        """The intact, strained column at rest (each array (ny,)).

        With a state holding ``extra['far_field']`` (the strip's relaxed rightmost column, see
        ``relaxed_extra``) its u_x, u_y; otherwise the ideal uniform uniaxial column (u_x = 0, u_y = 2δ_y y/H).
        """
        ny = self.grid.ny
        col = {"phi": np.ones(ny), "ux": np.zeros(ny), "uy": self.strain * self.y,
               "vx": np.zeros(ny), "vy": np.zeros(ny), "ax": np.zeros(ny), "ay": np.zeros(ny)}
        ff = state.extra.get("far_field") if state is not None else None
        if ff is not None:
            col["ux"] = np.asarray(ff["ux"], dtype=np.float64)
            col["uy"] = np.asarray(ff["uy"], dtype=np.float64)
        return col

    def relaxed_extra(self, ux: np.ndarray, uy: np.ndarray) -> dict:
        """Entries of ``state.extra`` taken from the relaxed u (ny, nx), before the noise; none by default."""
        return {}

    def fix_noisy_columns(self, ux: np.ndarray, uy: np.ndarray) -> None:
        """Restore column rules after the noise was added to the interior (in place); nothing by default."""

    def initial_state(self, dtype=np.float64, log=None) -> tuple[State, RelaxationReport]:
        """Relaxed initial state (float64 solve with ``relax_boundaries``, then cast) with the symmetry-breaking
        noise (``noise`` ξ, seeded by ``seed``) on u of the interior nodes; ``extra['x0']`` = 0."""
        g = self.grid
        phi = self.initial_phi()
        ux = np.zeros(g.shape)
        uy = np.repeat((self.strain * self.y)[:, None], g.nx, axis=1)
        report = relax(self.params, g, phi, ux, uy, self.relax_boundaries, tol=self.relax_tol,
                       max_iter=self.relax_max_iter, stress_scale=float(abs(self.params_stress_scale())), log=log)
        extra = self.relaxed_extra(ux, uy)
        if self.noise > 0:
            rng = np.random.default_rng(self.seed)
            ux[1:-1, 1:-1] += self.noise * rng.standard_normal((g.ny - 2, g.nx - 2))
            uy[1:-1, 1:-1] += self.noise * rng.standard_normal((g.ny - 2, g.nx - 2))
            self.fix_noisy_columns(ux, uy)
        s = State.zeros(g, dtype)
        s.phi[...] = phi
        s.ux[...] = ux
        s.uy[...] = uy
        s.extra["x0"] = 0.0
        s.extra.update(extra)
        return s, report

    def make_damping(self, bands: DampingBands) -> DampingBands:
        """The damping bands the setup runs with, from the configured ones (as they are by default)."""
        return bands

    # -- run-time rules ------------------------------------------------------
    def damping_profile(self, x0: float, x_tip: float | None) -> np.ndarray:
        """η(x) (nx,) (ξ c_s) of the columns when column 0 is at ``x0`` and the tip at ``x_tip``."""
        return self.damping_bands.profile(self.x_of(x0), x_tip)

    def treadmill_shift(self, state: State, x_tip: float, t: float | None = None) -> int:
        """Shift the window after the tip; returns the columns dropped (never any by default)."""
        return 0

    def crack_at_end(self, state: State, x_tip: float, margin: float | None = None) -> bool:
        """True when a crack without treadmill is within ``margin`` (default ``end_margin``) ξ of the right edge."""
        if self.treadmill:
            return False
        m = self.end_margin if margin is None else float(margin)
        x0 = state.extra.get("x0", 0.0)
        return bool(np.isfinite(x_tip) and x_tip > x0 + self.grid.width - m)

    def observe(self, state: State, row: dict) -> dict:
        """The ``extra_columns`` for this tick, a pure function of (state, row); none by default."""
        return {}

    # -- summary -------------------------------------------------------------
    def describe_extra(self) -> dict:
        """The setup's own entries of ``describe()`` (after the shared ones)."""
        return {"treadmill": self.treadmill}

    def describe(self) -> dict:
        """The setup's entry of summary.json."""
        return {"kind": self.name, "nx": self.grid.nx, "ny": self.grid.ny, "spacing": self.grid.spacing,
                "height": self.height, "width": self.grid.width, "delta_y": self.delta_y, "strain": self.strain,
                "W_over_Gamma0": self.w_over_gamma0, "crack_length": self.crack_length, **self.describe_extra()}
