"""Crack-tip tracking: the front of the crack's own φ < ½ region, damage events, tip speeds.

Pure functions of a φ field (and of tip histories). Lengths in ξ, times in ξ/c_s, speeds in c_s.
``x0`` is the x of column 0 (the treadmill shifts it), ``y0`` the y of row 0.

The crack (``crack_mask``) is the part of the broken region φ < ½ *connected* (8-connectivity,
``scipy.ndimage.label``) to the crack's mouth or wake — the components touching the left edge (the strip:
``anchor="left"``), or the component holding a given node (the centred seed: its centre node). A setup
names its own anchor (``dynfrac.setups.Setup.crack_anchor``). The tip (``locate_tip``) is the most advanced point of that region's φ = ½ contour,
sub-grid (linear interpolation along the row, parabola through the neighbouring rows' crossings); after a
split every branch front of it is in ``crack_fronts`` and the leading one is the tip. Damage that is not
connected to the crack — φ < ½ islands and φ < 0.9 spots whose component holds no crack node
(``damage_spots``) — is not the tip: ``track_tip`` reports it as an event (position, time), and refuses a
tip that advanced more than ``JUMP_MARGIN`` ξ beyond what the fastest wave allows since the previous
observation (an event; the front is then searched only up to the allowed x).

Speeds: ``smoothed_velocity`` is the run's trailing least-squares slope (causal, for the live run);
``savgol_speed`` is the centred Savitzky–Golay derivative for analysis, and ``stick_slip`` measures the
period and amplitude of the lattice stick–slip left in x(t) − smooth.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

#: φ below which a node is broken (the crack's contour level)
LEVEL = 0.5
#: φ below which an intact-side node counts as damaged (``damage_spots``)
DAMAGE_LEVEL = 0.9
#: ξ a tip may advance beyond c_max × (time since the previous observation) before it is a jump
JUMP_MARGIN = 3.0
#: ξ: events of one kind closer than this to an earlier one are the same event
EVENT_RADIUS = 5.0
#: default Savitzky–Golay window of the analysis speed (ξ/c_s)
SAVGOL_WINDOW = 4.0
#: at most this many events are kept (the first ones)
MAX_EVENTS = 200
#: ξ/c_s: the run's tip speed is the least-squares slope of x_tip(t) over this trailing window
#: (``smoothed_velocity``; the analysis' centred speeds of the Γ series use the same width)
VELOCITY_WINDOW = 1.0
#: ξ/c_s: v_max ignores the first moments, while the seeded φ profile relaxes (the run's own v_max and
#: the analysis' ``speed_report(transient=...)``)
TRANSIENT_TIME = 2.0

_EIGHT = np.ones((3, 3), dtype=int)


@dataclass(frozen=True)
class Tip:
    """Tip position (ξ); ``row`` is the grid row holding the most advanced crossing."""

    x: float
    y: float
    row: int
    found: bool = True


def _bbox(mask: np.ndarray):
    """(row slice, column slice) of the bounding box of ``mask``'s True nodes; None if there are none."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask[rows[0]:rows[-1] + 1].any(axis=0))
    return slice(int(rows[0]), int(rows[-1]) + 1), slice(int(cols[0]), int(cols[-1]) + 1)


def crack_mask(phi: np.ndarray, level: float = LEVEL, anchor="auto", x_cut: int | None = None) -> np.ndarray:
    """Boolean mask of the crack: the components of φ < level (8-connected) connected to ``anchor``.

    anchor: "left" — every component touching column 0 (the strip's mouth and wake); (j, i) — the
      component holding node (j, i) (the centred seed's centre); "auto" — "left" if any component touches
      column 0, else the largest component; "all" — every broken node (no connectivity rule).
    x_cut: columns > x_cut are not part of the crack (the jump guard's search limit).
    Returns an all-False mask when nothing broken is connected to the anchor. The labelling runs on the
    bounding box of the broken nodes only (the same components, a fraction of the cost on a large grid).
    """
    phi = np.asarray(phi)
    broken = phi < level
    if x_cut is not None:
        broken[:, max(int(x_cut) + 1, 0):] = False
    if isinstance(anchor, str) and anchor not in ("left", "auto", "all"):
        raise ValueError(f"crack_mask: anchor must be 'left', 'auto', 'all' or a (j, i) node, got {anchor!r}")
    if anchor == "all":
        return broken
    bb = _bbox(broken)
    out = np.zeros_like(broken)
    if bb is None:
        return out
    rs, cs = bb
    lab, n = ndimage.label(broken[bb], structure=_EIGHT)
    if isinstance(anchor, str):
        keep = np.unique(lab[:, 0]) if cs.start == 0 else np.zeros(0, dtype=lab.dtype)
        keep = keep[keep > 0]
        if keep.size == 0 and anchor == "auto":
            sizes = np.bincount(lab.ravel())
            sizes[0] = 0
            keep = np.array([int(np.argmax(sizes))])
        if keep.size == 0:
            return out
    else:
        j, i = (int(a) - int(o.start) for a, o in zip(anchor, bb))
        inside = 0 <= j < lab.shape[0] and 0 <= i < lab.shape[1]
        L = lab[j, i] if inside else 0
        if L == 0:  # the anchor node is intact: its nearest broken component
            jj, ii = np.nonzero(lab)
            k = int(np.argmin((jj - j) ** 2 + (ii - i) ** 2))
            L = lab[jj[k], ii[k]]
        keep = np.array([L])
    lut = np.zeros(n + 1, dtype=bool)
    lut[keep] = True
    out[bb] = lut[lab]
    return out


def row_fronts(phi: np.ndarray, level: float = LEVEL, mask: np.ndarray | None = None) -> np.ndarray:
    """Sub-grid x index (in columns) of the rightmost φ<level → φ≥level crossing per row; −inf if none.

    For each row, the rightmost node with φ < level (and in ``mask``, if given: the crack's nodes) is
    found and the crossing placed by linear interpolation towards its right neighbour.
    """
    ny, nx = phi.shape
    below = phi < level if mask is None else mask
    any_below = below.any(axis=1)
    # index of the last True per row
    last = nx - 1 - np.argmax(below[:, ::-1], axis=1)
    out = np.full(ny, -np.inf)
    rows = np.nonzero(any_below)[0]
    for j in rows:
        i = last[j]
        if i >= nx - 1:
            out[j] = float(nx - 1)
            continue
        a, b = float(phi[j, i]), float(phi[j, i + 1])
        frac = (level - a) / (b - a) if b != a else 0.0
        out[j] = i + min(max(frac, 0.0), 1.0)
    return out


def locate_tip(phi: np.ndarray, spacing: float, x0: float = 0.0, y0: float = 0.0, level: float = LEVEL, *,
               anchor="auto", x_max: float | None = None, mask: np.ndarray | None = None) -> Tip:
    """The most advanced point of the crack's φ = level contour, refined sub-grid in x and y.

    The crack is ``crack_mask(phi, level, anchor)`` (damage not connected to it is ignored); with
    ``x_max`` (ξ) only its nodes at x ≤ x_max count; ``mask`` overrides both (a precomputed crack mask).
    x: the rightmost row crossing, refined by the vertex of the parabola
    through it and its two neighbouring rows' crossings (which also gives y);
    a mirror-symmetric field gives y exactly on the symmetry row.
    """
    if mask is None:
        cut = None if x_max is None else int(np.floor((x_max - x0) / spacing + 1e-9))
        mask = crack_mask(phi, level, anchor, cut)
    fr = row_fronts(phi, level, mask)
    if not np.isfinite(fr).any():
        return Tip(np.nan, np.nan, -1, False)
    j = int(np.argmax(fr))
    xm = fr[j]
    dy = 0.0
    xv = xm
    if 0 < j < len(fr) - 1 and np.isfinite(fr[j - 1]) and np.isfinite(fr[j + 1]):
        a, c = fr[j - 1], fr[j + 1]
        curv = a - 2.0 * xm + c
        if curv < 0.0:
            dy = 0.5 * (a - c) / curv
            dy = min(max(dy, -0.5), 0.5)
            xv = xm - 0.25 * (a - c) * dy
    return Tip(x0 + xv * spacing, y0 + (j + dy) * spacing, j, True)


def smoothed_velocity(t: np.ndarray, x: np.ndarray, window: float) -> float:
    """Tip speed: least-squares slope of x(t) over the samples with t ≥ t_last − window.

    Returns nan with fewer than 3 samples in the window.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.size < 3:
        return float("nan")
    m = t >= t[-1] - window - 1e-12
    if m.sum() < 3:
        m = np.zeros_like(m)
        m[-3:] = True
    tt, xx = t[m], x[m]
    tt = tt - tt.mean()
    den = float(np.dot(tt, tt))
    if den == 0.0:
        return float("nan")
    return float(np.dot(tt, xx - xx.mean()) / den)


def crack_fronts(phi: np.ndarray, spacing: float, x0: float = 0.0, y0: float = 0.0, level: float = LEVEL, *,
                 anchor="auto", min_length: float = 1.0) -> list:
    """Every branch front of the crack (``diagnostics.branches.find_branches`` of the crack's own region:
    damage not connected to it is masked out), leading one first. [] if nothing is connected to the anchor."""
    from .branches import find_branches

    mask = crack_mask(phi, level, anchor)
    if not mask.any():
        return []
    masked = np.where(mask, phi, np.maximum(phi, 1.0))
    br = find_branches(masked, spacing, x0, y0, level=level, min_length=min_length)
    return sorted(br, key=lambda b: -b.x)


def damage_spots(phi: np.ndarray, crack: np.ndarray, spacing: float, x0: float = 0.0, y0: float = 0.0, *,
                 level: float = LEVEL, damage_level: float = DAMAGE_LEVEL) -> list[dict]:
    """Damage not connected to the crack: φ < level islands (kind "island") and φ < damage_level spots whose
    component (8-connected) holds no crack node and no island node (kind "damage").

    Each: kind, x, y (the node of least φ), phi_min, area (ξ², of its φ < damage_level or φ < level region),
    x_lo, x_hi, y_lo, y_hi (its extent). Works on the bounding box of φ < damage_level only.
    """
    phi = np.asarray(phi)
    out: list[dict] = []
    damaged = phi < max(damage_level, level)
    bb = _bbox(damaged)
    if bb is None:
        return out
    rs, cs = bb
    ph = phi[bb]
    dmg = damaged[bb]
    broken = ph < level
    islands = broken & ~np.asarray(crack)[bb]

    def describe(kind, region):
        jj, ii = np.nonzero(region)
        vals = ph[jj, ii]
        k = int(np.argmin(vals))
        jj, ii = jj + rs.start, ii + cs.start
        return {"kind": kind, "x": float(x0 + ii[k] * spacing), "y": float(y0 + jj[k] * spacing),
                "phi_min": float(vals[k]), "area": float(jj.size * spacing * spacing),
                "x_lo": float(x0 + ii.min() * spacing), "x_hi": float(x0 + ii.max() * spacing),
                "y_lo": float(y0 + jj.min() * spacing), "y_hi": float(y0 + jj.max() * spacing)}

    if islands.any():
        lab, n = ndimage.label(islands, structure=_EIGHT)
        for idx, sl in enumerate(ndimage.find_objects(lab), start=1):
            out.append(describe("island", _offset(lab[sl] == idx, sl, ph.shape)))
    lab9, n9 = ndimage.label(dmg, structure=_EIGHT)
    if n9:
        attached = np.zeros(n9 + 1, dtype=bool)  # components holding the crack or an island
        attached[lab9[broken]] = True
        free = np.flatnonzero(~attached[1:]) + 1
        if free.size:
            objs = ndimage.find_objects(lab9)
            for idx in free:
                sl = objs[idx - 1]
                out.append(describe("damage", _offset(lab9[sl] == idx, sl, ph.shape)))
    return out


def _offset(sub: np.ndarray, sl, shape) -> np.ndarray:
    full = np.zeros(shape, dtype=bool)
    full[sl] = sub
    return full


def _known(events: list[dict], spot: dict) -> bool:
    r = EVENT_RADIUS
    for e in events:
        if e.get("kind") == spot["kind"] and spot["x_lo"] - r <= e["x"] <= spot["x_hi"] + r \
                and spot["y_lo"] - r <= e["y"] <= spot["y_hi"] + r:
            return True
    return False


def track_tip(phi: np.ndarray, spacing: float, x0: float, y0: float, t: float, prev: dict | None = None,
              events: list | None = None, *, anchor="left", c_max: float = 2.0, margin: float = JUMP_MARGIN,
              level: float = LEVEL, damage_level: float = DAMAGE_LEVEL) -> tuple[Tip, list[dict]]:
    """One observation of the run's tip: the crack's front, damage events and the jump guard.

    prev: the previous observation {"t", "x", "y"} (None at the start). events: the run's event list; new
    events are appended to it (at most ``MAX_EVENTS``) and returned (for the log). Kinds:

    - "island" / "damage": ``damage_spots`` not reported before (within ``EVENT_RADIUS`` of an earlier one);
    - "tip_jump": the crack's front moved beyond x_allowed = prev.x + c_max (t − prev.t) + margin
      (c_max: the fastest wave speed, c_d). It is not followed: the front is searched at x ≤ x_allowed
      (the previous tip if none). Consecutive jumping observations extend one event (``count``, ``t_last``).
    """
    events = [] if events is None else events
    new: list[dict] = []
    crack = crack_mask(phi, level, anchor)
    tip = locate_tip(phi, spacing, x0, y0, level, mask=crack)
    if prev is not None and tip.found and np.isfinite(prev.get("x", np.nan)):
        allowed = float(prev["x"]) + c_max * max(float(t) - float(prev["t"]), 0.0) + margin
        if tip.x > allowed:
            last = events[-1] if events else None
            if last is not None and last.get("kind") == "tip_jump" and last.get("t_last") == prev["t"]:
                last["count"] += 1
                last["t_last"] = float(t)
                last["x_candidate_last"] = float(tip.x)
            else:
                ev = {"kind": "tip_jump", "t": float(t), "x": float(tip.x), "y": float(tip.y),
                      "x_from": float(prev["x"]), "x_allowed": allowed, "count": 1, "t_last": float(t)}
                new.append(ev)
            cut = int(np.floor((allowed - x0) / spacing + 1e-9))
            tip = locate_tip(phi, spacing, x0, y0, level, mask=crack_mask(phi, level, anchor, cut))
            if not tip.found:
                tip = Tip(float(prev["x"]), float(prev.get("y", np.nan)), -1, True)
    for spot in damage_spots(phi, crack, spacing, x0, y0, level=level, damage_level=damage_level):
        if not _known(events, spot) and not _known(new, spot):
            spot["t"] = float(t)
            new.append(spot)
    for ev in new:
        if len(events) < MAX_EVENTS:
            events.append(ev)
    return tip, new


def format_event(ev: dict) -> str:
    """One log line for an event of ``track_tip``."""
    if ev["kind"] == "tip_jump":
        return (f"event: tip jump at t = {ev['t']:.4g} ξ/c_s: the crack's front moved from x = {ev['x_from']:.4g} "
                f"to {ev['x']:.4g} ξ (y = {ev['y']:.3g}), beyond the {ev['x_allowed']:.4g} ξ the fastest wave "
                "allows; not followed")
    what = "broken island (φ < ½) not connected to the crack" if ev["kind"] == "island" else \
        "damage (φ < 0.9) away from the crack"
    return (f"event: {what} at t = {ev['t']:.4g} ξ/c_s, x = {ev['x']:.4g} ξ, y = {ev['y']:.4g} ξ "
            f"(φ_min = {ev['phi_min']:.3g}, area {ev['area']:.3g} ξ², x ∈ [{ev['x_lo']:.4g}, {ev['x_hi']:.4g}])")


# ------------------------------------------------------------------ speeds for analysis
def _uniform(t: np.ndarray, x: np.ndarray):
    m = np.isfinite(t) & np.isfinite(x)
    t, x = t[m], x[m]
    if t.size < 2:
        return t, x, t, x, float("nan")
    order = np.argsort(t, kind="stable")
    t, x = t[order], x[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    t, x = t[keep], x[keep]
    dt = float(np.median(np.diff(t))) if t.size > 1 else float("nan")
    n = int(round((t[-1] - t[0]) / dt)) + 1 if np.isfinite(dt) and dt > 0 else t.size
    tu = t[0] + dt * np.arange(n)
    return t, x, tu, np.interp(tu, t, x), dt


def savgol_speed(t, x, window: float = SAVGOL_WINDOW, polyorder: int = 3, deriv: int = 1) -> np.ndarray:
    """Centred Savitzky–Golay derivative dx/dt (deriv = 1; deriv = 0: the smoothed x) at the samples ``t``.

    window: the filter length in ξ/c_s (rounded to an odd number of samples ≥ polyorder + 2). The series is
    resampled uniformly (median step) and the result interpolated back; the ends use the polynomial fit of
    the first/last window (``mode="interp"``). NaN where t or x is not finite, or when the series is shorter
    than polyorder + 2 samples.
    """
    from scipy.signal import savgol_filter

    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    out = np.full(t.shape, np.nan)
    ts, xs, tu, xu, dt = _uniform(t, x)
    if tu.size < polyorder + 2 or not np.isfinite(dt) or dt <= 0:
        return out
    n = int(round(window / dt))
    n = max(n + (1 - n % 2), polyorder + 2 + (polyorder + 1) % 2)
    if n > tu.size:
        n = tu.size if tu.size % 2 else tu.size - 1
    if n <= polyorder:
        return out
    y = savgol_filter(xu, n, polyorder, deriv=deriv, delta=dt, mode="interp")
    m = np.isfinite(t) & np.isfinite(x)
    out[m] = np.interp(t[m], tu, y)
    return out


def stick_slip(t, x, window: float = SAVGOL_WINDOW, polyorder: int = 3, spacing: float | None = None) -> dict:
    """The lattice stick–slip: the residual r = x(t) − savgol(x)(t) of the tip history.

    Returns period (ξ/c_s, the power-spectrum peak of r, parabolic refinement), amplitude (ξ, √2 × rms of r:
    exact for a sinusoid), speed_amplitude (c_s, 2π amplitude / period), rms, the sampling interval and its
    Nyquist period (periods shorter than 2 samples alias), and, with ``spacing`` Δ, the lattice period Δ/v̄
    expected of a tip that sticks at each node (v̄: mean smoothed speed).
    """
    nan = float("nan")
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    ts, xs, tu, xu, dt = _uniform(t, x)
    res = {"period": nan, "amplitude": nan, "speed_amplitude": nan, "rms": nan, "sample_interval": dt,
           "nyquist_period": 2 * dt if np.isfinite(dt) else nan, "lattice_period": nan, "window": window}
    if tu.size < 16:
        return res
    smooth = savgol_speed(tu, xu, window, polyorder, deriv=0)
    r = xu - smooth
    r = r - r.mean()
    rms = float(np.sqrt(np.mean(r * r)))
    spec = np.abs(np.fft.rfft(r * np.hanning(r.size))) ** 2
    f = np.fft.rfftfreq(r.size, dt)
    k = int(np.argmax(spec[1:]) + 1)
    fk = f[k]
    if 1 < k < spec.size - 1:
        a, b, c = np.log(spec[k - 1] + 1e-300), np.log(spec[k] + 1e-300), np.log(spec[k + 1] + 1e-300)
        den = a - 2 * b + c
        if den < 0:
            fk = f[k] + max(min(0.5 * (a - c) / den, 0.5), -0.5) * (f[1] - f[0])
    amp = float(np.sqrt(2.0) * rms)
    per = float(1.0 / fk) if fk > 0 else nan
    res.update({"period": per, "amplitude": amp, "rms": rms,
                "speed_amplitude": float(2 * np.pi * amp / per) if np.isfinite(per) else nan})
    if spacing is not None:
        vbar = float(np.nanmean(savgol_speed(tu, xu, window, polyorder)))
        res["lattice_period"] = float(spacing / vbar) if vbar > 0 else nan
    return res


def _longest_run_above(t: np.ndarray, v: np.ndarray, c: float):
    """(duration, t_start, t_end, v_peak) of the longest contiguous stretch with v > c (0 and nan if none)."""
    above = np.isfinite(v) & (v > c)
    best = (0.0, float("nan"), float("nan"), float("nan"))
    i, n = 0, v.size
    while i < n:
        if not above[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and above[j + 1]:
            j += 1
        dur = float(t[j] - t[i])
        if dur > best[0] or np.isnan(best[1]):
            best = (dur, float(t[i]), float(t[j]), float(np.max(v[i:j + 1])))
        i = j + 1
    return best


def speed_report(t, x, *, window: float = SAVGOL_WINDOW, spacing: float | None = None, transient: float = 0.0,
                 limits: dict | None = None, sustained: float | None = None) -> dict:
    """Smoothed tip speed of a run and its comparison with the wave speeds (for ``dynfrac.analysis``).

    v = ``savgol_speed`` (centred, ``window`` ξ/c_s). Returns window, v_max (after ``transient``), t_v_max,
    v_end, v_mean (after the transient), stick_slip (``stick_slip``), and for each named limit in ``limits``
    (e.g. {"c_R_prestretched": 0.96, "c_s_prestretched": 1.0}) the longest stretch with v above it
    (``above[name]``: duration, t_start, t_end, v_peak, sustained = duration ≥ ``sustained``, default one
    window); ``warnings``: one line per sustained excess.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    v = savgol_speed(t, x, window)
    late = t > transient
    vl = np.where(late, v, np.nan)
    ok = np.isfinite(vl)
    nan = float("nan")
    out = {"window": float(window), "transient": float(transient),
           "v_max": float(np.nanmax(vl)) if ok.any() else nan,
           "t_v_max": float(t[np.nanargmax(vl)]) if ok.any() else nan,
           "v_end": float(v[np.isfinite(v)][-1]) if np.isfinite(v).any() else nan,
           "v_mean": float(np.nanmean(vl)) if ok.any() else nan,
           "stick_slip": stick_slip(t[late], x[late], window, spacing=spacing) if late.sum() >= 16 else None,
           "above": {}, "warnings": []}
    need = float(window if sustained is None else sustained)
    for name, c in (limits or {}).items():
        if c is None or not np.isfinite(c):
            continue
        dur, a, b, peak = _longest_run_above(t[late], vl[late], float(c))
        sus = bool(np.isfinite(a) and dur >= need)
        out["above"][name] = {"limit": float(c), "duration": dur, "t_start": a, "t_end": b, "v_peak": peak,
                              "sustained": sus}
        if sus:
            out["warnings"].append(
                f"sustained tip speed above {name} = {c:.4f} c_s: the smoothed speed (Savitzky–Golay, "
                f"{window:g} ξ/c_s) exceeds it for {dur:.3g} ξ/c_s (t = {a:.4g}–{b:.4g}), peak {peak:.4f} c_s")
    return out
