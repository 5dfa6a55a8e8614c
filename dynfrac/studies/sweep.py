"""Parameter sweeps: the sweep file, its validation, ``run_sweep`` and the results table.

Sweep file (TOML)
=================
::

    [sweep]
    name = "load-scan"            # optional; default: the file name without .toml
    mode = "grid"                 # "grid": outer product of the axes (default) | "zip": axes walked together
    # base = "base.toml"          # optional base configuration, path relative to this file
    # description = "…"           # optional, copied into the results
    # plot = "phase-diagram"      # optional: a study figure drawn at the end (see dynfrac.studies.presets)

    [base]                        # inline base configuration: any dynfrac config sections, merged over
    grid.height = 20.0            #   the `base` file key by key (or write nested tables [base.grid])
    grid.width = 40.0
    run.max_distance = 1.0

    [axes]                        # one entry per swept key, "section.key" = values
    "loading.w_over_gamma0" = [1.5, 2.0, 2.5]                  # explicit values (numbers, strings, booleans)
    "model.beta" = { start = 0.28, stop = 2.8, num = 3 }       # num values, both ends included
    # "model.g_delta" = { start = 1e-3, stop = 1.0, num = 4, log = true }   # geometric spacing
    # "setup.seed" = { start = 0, stop = 4, step = 2 }         # start, start+step, … up to stop (included)

    [linked]                      # optional: keys that follow an axis instead of adding a dimension
    "grid.height" = { with = "model.beta", values = [20.0, 30.0, 40.0] }

Rules (all checked before anything runs; a violation is a *sweep-file error*: one message, nothing
runs, ``dynfrac sweep`` exits 2):

- the file must be TOML, with an ``[axes]`` table holding at least one axis; top-level tables are
  ``sweep``, ``base``, ``axes``, ``linked`` and ``preset`` (metadata of the built-in presets);
- axis and linked keys must be known ``section.key`` configuration keys (``dynfrac config``), each
  swept at most once; ``[base]`` may only hold known sections and keys;
- a range table has ``start`` and ``stop`` and exactly one of ``num`` (≥ 1) or ``step`` (≠ 0, pointing
  from start to stop); ``log = true`` (geometric spacing, start and stop > 0) goes with ``num``;
  integer start/stop/step give integers; generated floats are rounded to 12 significant digits;
- grid mode: an axis's values must be distinct; zip mode: every axis has the same length;
- a linked key gives one value per value of the axis it follows (``with``; in zip mode it may be
  omitted: linked values then follow the common point dimension);
- at most 100 000 points.

A point whose *values* the configuration rejects (out of range, an unstable dt, a wrong type) is not a
sweep-file error: every point is validated up front with ``dynfrac.io.config_from_dict`` and one that
fails is recorded with status ``invalid`` and its one-line ``ConfigError`` message (in the table and in
``points/<p>/error.txt``) while the other points run.

Each point's configuration is the base with the point's values applied as overrides (so overriding
one of the exclusive pairs, e.g. ``model.gamma0`` over a base ``model.e_c``, replaces it), plus
``run.progress = false`` (no progress bars from parallel runs; the key does not enter the
configuration hash) and ``run.backend`` when a backend is forced.

The sweep directory
===================
::

    <out>/
      sweep.json             the resolved sweep: axes, linked keys, every point and its values
      points/<index>-<label>/  one dynfrac run directory per point (config.toml, timeseries.csv,
                             checkpoints/, summary.json, …, exactly as ``dynfrac run`` writes it), plus
                             log.txt (the run's messages), point.json (sessions, analysis, host) and,
                             for a failed point, error.txt
      results.csv            one row per point, sorted by index (columns below)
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

Results table
=============
``results.csv`` columns: ``index``, ``point`` (directory name), the axis keys, the linked keys, then
``status`` (a run's status: finished, wall-clock-limit, interrupted, non-finite, runaway; or invalid,
error, pending), ``reason``, ``steps``, ``t``, ``v_max``, ``d_over_H``, ``state`` (straight, oscillatory,
tip-split, tip-split-after-oscillation), ``v_c`` (speed at the oscillation onset), ``v_split`` (speed
5 ξ before the split point, ``analysis.SPLIT_LEAD``), ``wavelength`` (λ), ``amplitude`` (A), ``half_angle``
(split half-angle, degrees), ``gamma`` (Γ/μξ from the dissipation, Γ0 + χ⁻¹v∫(∂_xφ)²dV, at the analysed
snapshot), ``ell`` (ℓ/ξ), ``error``; the analysis columns come from ``summary["analysis"]`` (state;
path.v_c, path.v_split, path.wavelength, path.amplitude; split.half_angle; gamma.Gamma_diss_snapshot; ell). Missing
values are empty; floats are written in shortest round-trip form. The table depends only on the run
directories, so it is identical whichever executor ran the points; wall times live in timings.csv.

``results.zarr`` holds the same columns as variables: in grid mode over the dimensions named by the
axis keys (coordinates = axis values; linked keys are coordinates along their leader's dimension), in
zip mode over the dimension ``point`` with the axis keys as coordinates; ``index`` and ``run_dir`` (the
point's run directory relative to the sweep directory) are variables too.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import shutil
import sys
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "SweepError",
    "Axis",
    "Linked",
    "Point",
    "SweepSpec",
    "SweepResult",
    "load_sweep",
    "sweep_from_dict",
    "run_sweep",
    "point_config",
    "collect_rows",
    "write_results",
    "open_results",
    "read_results_csv",
    "RESULT_COLUMNS",
    "ANALYSIS_KEYS",
    "FAILED_STATUSES",
]

MAX_POINTS = 100_000
MAX_AXIS_VALUES = 10_000
TOP_LEVEL = ("sweep", "base", "axes", "linked", "preset")
SWEEP_KEYS = ("name", "mode", "base", "description", "plot")

#: Columns after the axis and linked keys, in order.
RESULT_COLUMNS = ["status", "reason", "steps", "t", "v_max", "d_over_H", "state", "v_c", "v_split", "wavelength",
                  "amplitude", "half_angle", "gamma", "ell", "error"]
#: Table columns taken from summary["analysis"] (``dynfrac.analysis.analyze_run``): dotted paths into
#: it, first match wins; then, as a fallback for other layouts, the bare names searched anywhere.
ANALYSIS_KEYS: dict[str, tuple[str, ...]] = {
    "state": ("state", "crack_state"),
    "v_c": ("path.v_c", "v_c"),
    "v_split": ("path.v_split", "v_split"),
    "wavelength": ("path.wavelength", "wavelength"),
    "amplitude": ("path.amplitude", "amplitude"),
    "half_angle": ("split.half_angle", "half_angle"),
    "gamma": ("gamma.Gamma_diss_snapshot", "Gamma_diss_snapshot"),
    "ell": ("ell", "nonlinear_length"),
}
_STRING_COLUMNS = {"status", "reason", "state", "error"}
#: statuses counted as a failed point (``dynfrac sweep`` then exits 3)
FAILED_STATUSES = frozenset({"invalid", "error", "non-finite", "runaway"})

# mutually exclusive configuration keys (as in dynfrac.io.config): giving one removes the other
_EXCLUSIVE = {("model", "e_c"): "gamma0", ("model", "gamma0"): "e_c",
              ("loading", "w_over_gamma0"): "delta_y", ("loading", "delta_y"): "w_over_gamma0"}


# --------------------------------------------------------------------------- errors
class SweepError(Exception):
    """A malformed sweep file (or sweep request). ``str(err)`` is one line: ``where: problem``."""

    def __init__(self, where: str, problem: str):
        self.where = str(where)
        self.problem = " ".join(str(problem).split())
        super().__init__(f"{self.where}: {self.problem}" if self.where else self.problem)

    def __reduce__(self):
        return (type(self), (self.where, self.problem))


def _q(key: str) -> str:
    """A dotted configuration key as written inside a TOML table: axes."model.beta"."""
    return f'"{key}"'


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, Mapping):
        return "a table"
    if isinstance(v, list):
        return f"an array of {len(v)}"
    return f"{v!r}"


# --------------------------------------------------------------------------- the spec
@dataclass(frozen=True)
class Axis:
    """One swept configuration key and its values."""

    key: str
    values: tuple

    @property
    def short(self) -> str:
        return self.key.split(".", 1)[1]


@dataclass(frozen=True)
class Linked:
    """A key whose values follow an axis (``leader``; None = the zip mode's point dimension)."""

    key: str
    leader: str | None
    values: tuple


@dataclass(frozen=True)
class Point:
    """One point of a sweep: its index, position on the axes, configuration values and directory name."""

    index: int
    position: tuple  # index along each axis (grid) or (index,) (zip)
    values: dict  # {dotted key: value} for axes and linked keys, in column order
    label: str
    dirname: str

    def describe(self) -> str:
        return ", ".join(f"{k.split('.', 1)[1]}={_label_value(v)}" for k, v in self.values.items())


@dataclass
class SweepSpec:
    """A validated sweep (see the module docstring); build it with :func:`load_sweep`."""

    name: str
    mode: str
    base: dict
    axes: list[Axis]
    linked: list[Linked] = field(default_factory=list)
    description: str = ""
    plot: str | None = None
    preset: dict = field(default_factory=dict)
    source: str | None = None

    @property
    def keys(self) -> list[str]:
        """Axis keys then linked keys (the value columns of the table)."""
        return [a.key for a in self.axes] + [lk.key for lk in self.linked]

    @property
    def shape(self) -> tuple[int, ...]:
        if self.mode == "zip":
            return (len(self.axes[0].values),)
        return tuple(len(a.values) for a in self.axes)

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    def points(self) -> list[Point]:
        """Every point, in index order (grid: the first axis varies slowest)."""
        import itertools

        n = self.n_points
        width = max(3, len(str(n - 1)))
        axis_pos = {a.key: k for k, a in enumerate(self.axes)}
        if self.mode == "zip":
            positions = [(i,) for i in range(n)]
        else:
            positions = list(itertools.product(*[range(len(a.values)) for a in self.axes]))
        shorts = [a.short for a in self.axes]
        if len(set(shorts)) < len(shorts):  # ambiguous short names: use the full keys
            shorts = [a.key for a in self.axes]
        out = []
        for i, pos in enumerate(positions):
            values = {}
            for k, a in enumerate(self.axes):
                values[a.key] = a.values[pos[0] if self.mode == "zip" else pos[k]]
            for lk in self.linked:
                j = pos[0] if (self.mode == "zip" or lk.leader is None) else pos[axis_pos[lk.leader]]
                values[lk.key] = lk.values[j]
            label = "_".join(f"{s}-{_label_value(values[a.key])}" for s, a in zip(shorts, self.axes))
            label = _safe(label)
            out.append(Point(i, tuple(pos), values, label, f"{i:0{width}d}-{label}"))
        return out

    def to_dict(self) -> dict:
        """The resolved sweep as plain data (written to sweep.json)."""
        return json.loads(json.dumps(self._dict(), default=str))

    def _dict(self) -> dict:
        return {
            "name": self.name,
            "mode": self.mode,
            "description": self.description,
            "plot": self.plot,
            "source": self.source,
            "preset": self.preset,
            "base": self.base,
            "axes": {a.key: list(a.values) for a in self.axes},
            "linked": {lk.key: {"with": lk.leader, "values": list(lk.values)} for lk in self.linked},
            "shape": list(self.shape),
        }


def _label_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _safe(s: str, limit: int = 80) -> str:
    s = re.sub(r"[^A-Za-z0-9._+-]+", "-", s).strip("-") or "point"
    return s[:limit].rstrip("-_.")


# --------------------------------------------------------------------------- parsing
def load_sweep(sweep, *, base_dir: str | Path | None = None) -> SweepSpec:
    """A validated :class:`SweepSpec` from a path to a sweep TOML file, a parsed dict, or a SweepSpec.

    Raises :class:`SweepError` (one line) for anything malformed; point values are *not* checked
    against the configuration here (see :func:`point_config`).
    """
    if isinstance(sweep, SweepSpec):
        return sweep
    if isinstance(sweep, Mapping):
        return sweep_from_dict(sweep, base_dir=base_dir)
    path = Path(sweep)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise SweepError(str(path), f"cannot read sweep file: {e.strerror or e}") from None
    try:
        doc = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise SweepError(str(path), f"not UTF-8 text: {e.reason} at byte {e.start}") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(str(path), f"TOML syntax error: {e}") from None
    return sweep_from_dict(doc, base_dir=path.parent if base_dir is None else base_dir, source=str(path),
                           default_name=path.stem)


def sweep_from_dict(doc: Mapping, *, base_dir: str | Path | None = None, source: str | None = None,
                    default_name: str = "sweep") -> SweepSpec:
    """Validate a parsed sweep document (see the module docstring)."""
    try:
        return _parse(doc, Path(base_dir) if base_dir is not None else Path.cwd(), source, default_name)
    except SweepError as e:
        if source and not e.where.startswith(source):
            raise SweepError(f"{source}: {e.where}" if e.where else source, e.problem) from None
        raise


def _parse(doc, base_dir: Path, source, default_name) -> SweepSpec:
    from dynfrac.io.config import SECTIONS

    if not isinstance(doc, Mapping):
        raise SweepError("sweep", f"must be a TOML document of tables, got {_fmt(doc)}")
    for k in doc:
        if k not in TOP_LEVEL:
            raise SweepError(str(k), f"unknown top-level table; allowed: {', '.join(f'[{t}]' for t in TOP_LEVEL)}")
        if not isinstance(doc[k], Mapping):
            raise SweepError(str(k), f"must be a table ([{k}]), got {_fmt(doc[k])}")
    sw = dict(doc.get("sweep", {}))
    for k in sw:
        if k not in SWEEP_KEYS:
            raise SweepError(f"sweep.{k}", f"unknown key; [sweep] allows: {', '.join(SWEEP_KEYS)}")
    name = sw.get("name", default_name)
    if not isinstance(name, str) or not name.strip():
        raise SweepError("sweep.name", f"must be a non-empty string, got {_fmt(name)}")
    mode = sw.get("mode", "grid")
    if mode not in ("grid", "zip"):
        raise SweepError("sweep.mode", f"must be \"grid\" or \"zip\", got {_fmt(mode)}")
    description = sw.get("description", "")
    if not isinstance(description, str):
        raise SweepError("sweep.description", f"must be a string, got {_fmt(description)}")
    plot = sw.get("plot")
    if plot is not None:
        from .presets import STUDIES

        if plot not in STUDIES:
            raise SweepError("sweep.plot", f"unknown study figure {_fmt(plot)}; known: {', '.join(STUDIES)}")

    # ---- base configuration
    base: dict = {}
    if "base" in sw:
        bpath = sw["base"]
        if not isinstance(bpath, str) or not bpath:
            raise SweepError("sweep.base", f"must be a path (string) relative to the sweep file, got {_fmt(bpath)}")
        p = Path(bpath)
        p = p if p.is_absolute() else base_dir / p
        try:
            btext = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise SweepError("sweep.base", f"cannot read base configuration {str(p)!r}: {getattr(e, 'strerror', None) or e}") from None
        try:
            bdoc = tomllib.loads(btext)
        except tomllib.TOMLDecodeError as e:
            raise SweepError("sweep.base", f"{p}: TOML syntax error: {e}") from None
        _check_base(bdoc, f"{p}", SECTIONS)
        base = {s: dict(t) for s, t in bdoc.items()}
    inline = doc.get("base", {})
    _check_base(inline, "base", SECTIONS)
    for section, table in inline.items():
        merged = base.setdefault(section, {})
        for key, value in table.items():
            other = _EXCLUSIVE.get((section, key))
            if other is not None:
                merged.pop(other, None)
            merged[key] = value

    # ---- axes
    if "axes" not in doc:
        raise SweepError("axes", "missing: a sweep needs an [axes] table with at least one \"section.key\" = values")
    raw_axes = doc["axes"]
    if not raw_axes:
        raise SweepError("axes", "is empty: give at least one \"section.key\" = values")
    axes = []
    for key, spec in _flatten_axis_table(raw_axes):
        _check_key(key, f"axes.{_q(key)}", SECTIONS)
        values = _axis_values(spec, f"axes.{_q(key)}")
        if mode == "grid":
            _check_distinct(values, f"axes.{_q(key)}")
        axes.append(Axis(key, values))
    if mode == "zip":
        lengths = {a.key: len(a.values) for a in axes}
        if len(set(lengths.values())) > 1:
            desc = ", ".join(f"{k}: {n}" for k, n in lengths.items())
            raise SweepError("axes", f"zip mode needs axes of equal length, got {desc}")

    # ---- linked keys
    linked = []
    seen = {a.key for a in axes}
    for key, spec in _flatten_axis_table(doc.get("linked", {}), linked=True):
        where = f"linked.{_q(key)}"
        _check_key(key, where, SECTIONS)
        if key in seen:
            raise SweepError(where, "this key is already swept (each key may appear once in [axes] and [linked])")
        if not isinstance(spec, Mapping):
            raise SweepError(where, f"must be a table {{ with = \"axis key\", values = [...] }}, got {_fmt(spec)}")
        extra = set(spec) - {"with", "values"}
        if extra:
            raise SweepError(f"{where}.{sorted(extra)[0]}", "unknown key; a linked key allows: with, values")
        leader = spec.get("with")
        if leader is None and mode == "grid":
            raise SweepError(where, "needs with = \"axis key\" (the axis it follows)")
        if leader is not None and leader not in {a.key for a in axes}:
            raise SweepError(f"{where}.with", f"must name an axis of [axes] ({', '.join(a.key for a in axes)}), got {_fmt(leader)}")
        if "values" not in spec:
            raise SweepError(where, "needs values = [...] (one per value of the axis it follows)")
        values = _axis_values(spec["values"], f"{where}.values", allow_range=True)
        n = len(next(a for a in axes if a.key == leader).values) if leader is not None else len(axes[0].values)
        if len(values) != n:
            what = f"axis {leader}" if leader is not None else "the zip axes"
            raise SweepError(f"{where}.values", f"needs {n} values (one per value of {what}), got {len(values)}")
        seen.add(key)
        linked.append(Linked(key, leader, values))

    meta = doc.get("preset", {})
    spec = SweepSpec(name=name.strip(), mode=mode, base=base, axes=axes, linked=linked, description=description,
                     plot=plot, preset=dict(meta), source=source)
    if spec.n_points > MAX_POINTS:
        raise SweepError("axes", f"{spec.n_points} points: at most {MAX_POINTS} allowed")
    return spec


def _flatten_axis_table(table: Mapping, linked: bool = False):
    """(dotted key, spec) pairs; TOML may have split an unquoted a.b key into nested tables."""
    for k, v in table.items():
        if "." in k or not isinstance(v, Mapping) or _is_axis_spec(v, linked):
            yield k, v
        else:
            for k2, v2 in v.items():
                yield f"{k}.{k2}", v2


def _is_axis_spec(v: Mapping, linked: bool) -> bool:
    keys = {"with", "values"} if linked else {"start", "stop", "num", "step", "log"}
    return bool(set(v) & keys)


def _check_key(key, where: str, sections) -> None:
    if not isinstance(key, str) or key.count(".") != 1 or not all(key.split(".")):
        raise SweepError(where, "must be a configuration key \"section.key\"")
    section, name = key.split(".")
    if section not in sections:
        raise SweepError(where, f"unknown section {section!r}; allowed sections: {', '.join(sections)}")
    fields = sections[section].model_fields
    if name not in fields:
        raise SweepError(where, f"unknown key; [{section}] allows: {', '.join(fields)}")


def _check_base(doc, where: str, sections) -> None:
    if not isinstance(doc, Mapping):
        raise SweepError(where, f"must be a table of configuration sections, got {_fmt(doc)}")
    for section, table in doc.items():
        if section not in sections:
            raise SweepError(f"{where}.{section}", f"unknown section; allowed sections: {', '.join(sections)}")
        if not isinstance(table, Mapping):
            raise SweepError(f"{where}.{section}", f"must be a table, got {_fmt(table)}")
        fields = sections[section].model_fields
        for key in table:
            if key not in fields:
                raise SweepError(f"{where}.{section}.{key}", f"unknown key; [{section}] allows: {', '.join(fields)}")


def _scalar_ok(v) -> bool:
    return isinstance(v, (bool, int, float, str))


def _clean(x: float) -> float:
    return float(f"{x:.12g}")


def _axis_values(spec, where: str, allow_range: bool = True) -> tuple:
    if isinstance(spec, list):
        if not spec:
            raise SweepError(where, "is an empty array: give at least one value")
        if len(spec) > MAX_AXIS_VALUES:
            raise SweepError(where, f"{len(spec)} values: at most {MAX_AXIS_VALUES} allowed")
        for v in spec:
            if not _scalar_ok(v):
                raise SweepError(where, f"values must be numbers, strings or booleans, got {_fmt(v)}")
            if isinstance(v, float) and not math.isfinite(v):
                raise SweepError(where, f"values must be finite, got {v!r}")
        return tuple(spec)
    if not isinstance(spec, Mapping) or not allow_range:
        raise SweepError(where, "must be an array of values or a range table { start, stop, num } / "
                                f"{{ start, stop, step }}, got {_fmt(spec)}")
    extra = set(spec) - {"start", "stop", "num", "step", "log"}
    if extra:
        raise SweepError(f"{where}.{sorted(extra)[0]}", "unknown key; a range allows: start, stop, num, step, log")
    for k in ("start", "stop"):
        if k not in spec:
            raise SweepError(where, f"a range needs {k}")
        v = spec[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SweepError(f"{where}.{k}", f"must be a finite number, got {_fmt(v)}")
    start, stop = spec["start"], spec["stop"]
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise SweepError(f"{where}.log", f"must be true or false, got {_fmt(log)}")
    has_num, has_step = "num" in spec, "step" in spec
    if has_num == has_step:
        raise SweepError(where, "a range needs exactly one of num (how many values) or step (their spacing)")
    import numpy as np

    if has_num:
        num = spec["num"]
        if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_AXIS_VALUES:
            raise SweepError(f"{where}.num", f"must be an integer from 1 to {MAX_AXIS_VALUES}, got {_fmt(num)}")
        if log:
            if not (start > 0 and stop > 0):
                raise SweepError(where, f"log = true needs start > 0 and stop > 0, got {start!r} and {stop!r}")
            raw = np.geomspace(start, stop, num) if num > 1 else np.array([float(start)])
        else:
            raw = np.linspace(start, stop, num) if num > 1 else np.array([float(start)])
        vals = [_clean(x) for x in raw]
        if num >= 1:  # the ends exactly as written
            vals[0] = float(start)
            if num > 1:
                vals[-1] = float(stop)
        ints = all(isinstance(v, int) for v in (start, stop)) and not log and all(float(v).is_integer() for v in vals)
        if ints:
            vals = [int(round(v)) for v in vals]
        if len(vals) > 1 and len(set(vals)) < len(vals):
            raise SweepError(where, "the range gives repeated values (e.g. integer rounding); use fewer values")
        return tuple(vals)
    if log:
        raise SweepError(f"{where}.log", "log = true goes with num (geometric spacing), not with step")
    step = spec["step"]
    if isinstance(step, bool) or not isinstance(step, (int, float)) or not math.isfinite(step) or step == 0:
        raise SweepError(f"{where}.step", f"must be a finite non-zero number, got {_fmt(step)}")
    if (stop - start) * step < 0:
        raise SweepError(f"{where}.step", f"points away from stop ({start!r} → {stop!r} with step {step!r})")
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    if count > MAX_AXIS_VALUES:
        raise SweepError(where, f"the range gives {count} values: at most {MAX_AXIS_VALUES} allowed")
    if all(isinstance(v, int) and not isinstance(v, bool) for v in (start, stop, step)):
        return tuple(start + k * step for k in range(count))
    return tuple(_clean(start + k * step) for k in range(count))


def _check_distinct(values: tuple, where: str) -> None:
    seen = set()
    for v in values:
        k = ("b", v) if isinstance(v, bool) else ("n", float(v)) if isinstance(v, (int, float)) else ("s", v)
        if k in seen:
            raise SweepError(where, f"values must be distinct in grid mode, {v!r} appears twice")
        seen.add(k)


# --------------------------------------------------------------------------- points → configs
def point_overrides(point: Point, backend: str | None = None) -> dict:
    ov = dict(point.values)
    ov["run.progress"] = False
    if backend:
        ov["run.backend"] = backend
    return ov


def point_config(spec: SweepSpec, point: Point, backend: str | None = None):
    """The validated Config of ``point`` (raises dynfrac.io.ConfigError)."""
    from dynfrac.io import config_from_dict

    return config_from_dict(spec.base, point_overrides(point, backend))


# --------------------------------------------------------------------------- rows
def _find(d, names: tuple[str, ...]):
    """The first of ``names`` (dotted paths) found in ``d``; then the last components searched anywhere."""
    if not isinstance(d, Mapping):
        return None
    for n in names:
        cur = d
        for part in n.split("."):
            cur = cur.get(part) if isinstance(cur, Mapping) else None
        if cur is not None and not isinstance(cur, Mapping):
            return cur
    return _search(d, tuple(n.rsplit(".", 1)[-1] for n in names), 0)


def _search(d, names, depth):
    if not isinstance(d, Mapping) or depth > 4:
        return None
    for n in names:
        if n in d and d[n] is not None and not isinstance(d[n], Mapping):
            return d[n]
    for v in d.values():
        r = _search(v, names, depth + 1) if isinstance(v, Mapping) else None
        if r is not None:
            return r
    return None


def _num(v):
    if v is None or isinstance(v, bool):
        return None if v is None else float(v)
    if isinstance(v, (int, float)):
        return float(v)
    try:
        import numpy as np

        if isinstance(v, np.generic) and np.ndim(v) == 0:
            return float(v)
    except Exception:  # noqa: BLE001
        pass
    return None


def _read_json(p: Path):
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def point_row(spec: SweepSpec, point: Point, out_dir: Path, invalid: str | None = None,
              fallback: dict | None = None) -> dict:
    """The table row of ``point``, from its run directory (or ``fallback``, a record from the worker)."""
    pdir = Path(out_dir) / "points" / point.dirname
    row: dict[str, Any] = {"index": point.index, "point": point.dirname, **point.values}
    for c in RESULT_COLUMNS:
        row[c] = None
    if invalid is not None:
        row.update(status="invalid", error=invalid)
        return row
    err = pdir / "error.txt"
    if fallback is not None and fallback.get("status") == "error" and fallback.get("error") and not err.is_file():
        row.update(status="error", error=fallback["error"])
        return row
    if err.is_file():
        try:
            first = err.read_text(encoding="utf-8").strip().splitlines()
        except OSError:
            first = []
        row.update(status="error", error=first[0] if first else "error")
        return row
    summary = _read_json(pdir / "summary.json")
    pjson = _read_json(pdir / "point.json") or {}
    if summary is None and fallback is not None:
        summary = fallback.get("summary")
        pjson = {**pjson, **({"analysis": fallback["analysis"]} if fallback.get("analysis") is not None else {})}
    if not isinstance(summary, Mapping):
        row["status"] = "pending"
        return row
    row.update(status=summary.get("status"), reason=summary.get("reason"), steps=_num(summary.get("step")),
               t=_num(summary.get("t")), v_max=_num(summary.get("v_max")), d_over_H=_num(summary.get("d_over_H")))
    analysis = summary.get("analysis")
    if not isinstance(analysis, Mapping):
        analysis = pjson.get("analysis")
    if isinstance(analysis, Mapping):
        for col, names in ANALYSIS_KEYS.items():
            v = _find(analysis, names)
            if col == "state":
                row[col] = v if isinstance(v, str) else None
            else:
                row[col] = _num(v)
    if row["steps"] is not None:
        row["steps"] = int(row["steps"])
    return row


def collect_rows(spec: SweepSpec, out_dir: str | Path, invalid: Mapping[int, str] | None = None,
                 fallbacks: Mapping[int, dict] | None = None) -> list[dict]:
    """The results table (list of rows in index order) built from the run directories."""
    invalid = invalid or {}
    fallbacks = fallbacks or {}
    return [point_row(spec, p, Path(out_dir), invalid.get(p.index), fallbacks.get(p.index)) for p in spec.points()]


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _columns(spec: SweepSpec) -> list[str]:
    return ["index", "point", *spec.keys, *RESULT_COLUMNS]


def _csv_text(spec: SweepSpec, rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = _columns(spec)
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def read_results_csv(path: str | Path) -> list[dict]:
    """The rows of a results.csv as dicts of strings (empty string = missing)."""
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def results_dataset(spec: SweepSpec, rows: list[dict]):
    """The results as an xarray Dataset over the axes (grid) or the point dimension (zip)."""
    import numpy as np
    import xarray as xr

    points = spec.points()
    if spec.mode == "zip":
        dims = ("point",)
        coords = {"point": np.arange(len(points))}
        for a in spec.axes:
            coords[a.key] = ("point", _coord_array(a.values))
        for lk in spec.linked:
            coords[lk.key] = ("point", _coord_array(lk.values))
    else:
        dims = tuple(a.key for a in spec.axes)
        coords = {a.key: _coord_array(a.values) for a in spec.axes}
        for lk in spec.linked:
            coords[lk.key] = (lk.leader, _coord_array(lk.values))
    shape = spec.shape
    data_vars = {}
    for col in ["index", "run_dir", *RESULT_COLUMNS]:
        if col in _STRING_COLUMNS or col == "run_dir":
            arr = np.empty(shape, dtype=object)
            arr[...] = ""
        elif col == "index":
            arr = np.full(shape, -1, dtype=np.int64)
        else:
            arr = np.full(shape, np.nan)
        for p, r in zip(points, rows):
            v = f"points/{r['point']}" if col == "run_dir" else r.get(col)
            if v is None:
                continue
            arr[p.position] = v if arr.dtype == object else v
        data_vars[col] = (dims, arr)
    attrs = {"name": spec.name, "mode": spec.mode, "axes": json.dumps([a.key for a in spec.axes]),
             "linked": json.dumps({lk.key: lk.leader for lk in spec.linked}), "description": spec.description,
             "plot": spec.plot or ""}
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def _coord_array(values):
    import numpy as np

    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        if all(isinstance(v, int) for v in values):
            return np.array(values, dtype=np.int64)
        return np.array(values, dtype=np.float64)
    arr = np.empty(len(values), dtype=object)
    arr[:] = [str(v) for v in values]
    return arr


def write_results(spec: SweepSpec, out_dir: str | Path, rows: list[dict], zarr: bool = True) -> None:
    """Write results.csv (atomically) and results.zarr (into a temporary directory, then renamed)."""
    from dynfrac.io import atomic_write_text

    out = Path(out_dir)
    atomic_write_text(out / "results.csv", _csv_text(spec, rows))
    if not zarr:
        return
    ds = results_dataset(spec, rows)
    tmp = out / f".results.zarr.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds.to_zarr(tmp, mode="w", consolidated=False)
    final = out / "results.zarr"
    old = out / f".results.zarr.old-{os.getpid()}"
    if final.exists():
        os.replace(final, old)
    os.replace(tmp, final)
    shutil.rmtree(old, ignore_errors=True)


def open_results(out_dir: str | Path):
    """The results Dataset of a sweep directory (loaded into memory); ``attrs["out_dir"]`` is set."""
    import warnings

    import xarray as xr

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = xr.open_zarr(Path(out_dir) / "results.zarr", consolidated=False).load()
    ds.attrs["out_dir"] = str(out_dir)
    return ds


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


# --------------------------------------------------------------------------- running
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
    from .executors import analysis_available

    if not analysis_available():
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

    from . import executors as ex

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
