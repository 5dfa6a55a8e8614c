"""The sweep file: its spec types (``SweepSpec``, ``Axis``, ``Linked``, ``Point``), its parser and
validation (``load_sweep``, ``sweep_from_dict``, ``SweepError``), and each point's configuration
(``point_config``). Running a sweep: ``dynfrac.studies.sweep``; its table: ``dynfrac.studies.results``.

Sweep file (TOML)
=================
::

    [sweep]
    name = "load-scan"            # optional; default: the file name without .toml
    mode = "grid"                 # "grid": outer product of the axes (default) | "zip": axes walked together
    # base = "base.toml"          # optional base configuration, path relative to this file
    # description = "…"           # optional, copied into the results
    # plot = "phase-diagram"      # optional: a study figure drawn at the end (see dynfrac.studies.figures)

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
"""
from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from dynfrac.config import EXCLUSIVE_KEYS, SECTIONS, ConfigError, read_toml_document

__all__ = [
    "SweepError",
    "Axis",
    "Linked",
    "Point",
    "SweepSpec",
    "load_sweep",
    "sweep_from_dict",
    "point_overrides",
    "point_config",
]

MAX_POINTS = 100_000
MAX_AXIS_VALUES = 10_000
TOP_LEVEL = ("sweep", "base", "axes", "linked", "preset")
SWEEP_KEYS = ("name", "mode", "base", "description", "plot")



# --------------------------------------------------------------------------- errors
class SweepError(Exception):
    """A malformed sweep file (or sweep request). ``str(err)`` is one line: ``where: problem``."""

    def __init__(self, where: str, problem: str):
        self.where = str(where)
        self.problem = " ".join(str(problem).split())
        super().__init__(f"{self.where}: {self.problem}" if self.where else self.problem)

    def __reduce__(self):
        return (type(self), (self.where, self.problem))


def _read_error(err: ConfigError) -> OSError | UnicodeDecodeError | None:
    """The OSError or UnicodeDecodeError that ``read_toml_document`` turned into ``err`` (its context: it
    raises inside the handler), or None for a TOML syntax error; the sweep messages quote it as they always have."""
    cause = err.__context__
    return cause if isinstance(cause, (OSError, UnicodeDecodeError)) else None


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
        doc = read_toml_document(path)
    except ConfigError as e:
        cause = _read_error(e)
        if isinstance(cause, OSError):
            raise SweepError(str(path), f"cannot read sweep file: {cause.strerror or cause}") from None
        raise SweepError(str(path), e.problem) from None  # not UTF-8 text / TOML syntax error: the same words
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
        from .figures import STUDIES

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
            bdoc = read_toml_document(p)
        except ConfigError as e:
            cause = _read_error(e)
            if cause is not None:
                raise SweepError("sweep.base", f"cannot read base configuration {str(p)!r}: "
                                               f"{getattr(cause, 'strerror', None) or cause}") from None
            raise SweepError("sweep.base", f"{p}: {e.problem}") from None  # "TOML syntax error: …"
        _check_base(bdoc, f"{p}", SECTIONS)
        base = {s: dict(t) for s, t in bdoc.items()}
    inline = doc.get("base", {})
    _check_base(inline, "base", SECTIONS)
    for section, table in inline.items():
        merged = base.setdefault(section, {})
        for key, value in table.items():
            other = EXCLUSIVE_KEYS.get((section, key))  # giving one removes the other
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
