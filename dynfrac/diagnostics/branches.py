"""Tip-splitting: branches of the broken region φ < ½, their tips and the splitting angle.

Pure functions of a φ field (ny, nx) indexed [j, i] (j along y). Lengths in ξ;
``x0`` is the x of column 0 (the treadmill shifts it), ``y0`` the y of row 0;
angles in degrees, counter-clockwise from the parent crack's direction.

Method (``find_branches``):

1. The broken region is φ < level (½). Its connected components are labelled
   (8-connectivity); the parent crack is the largest component.
2. The component is cut column by column. In each column it is a set of
   disjoint intervals of broken nodes separated by intact ones; each interval's
   ends are placed sub-grid where φ crosses the level, and its centre (the mean
   of the two ends) is a point of a branch centreline (for a band of symmetric
   profile the midpoint of a vertical chord lies on its centreline).
3. Intervals of consecutive columns that touch (8-connectivity) are chained
   into segments. A segment that continues into two or more intervals ends
   there and its continuations become child branches; the split point is the
   parent's last centre. Segments that touch into one interval merge.
4. Leaves of this tree are the branches. Leaves shorter than ``min_length``
   (ξ, along x from their split) are notches of a blunt tip rather than
   branches: they are pruned (a parent left with one child absorbs it; with
   none, it absorbs its most advanced short child, so the tip is kept).
5. A branch tip is the most advanced point of its φ = level contour: per row
   of the branch's last columns, the rightmost broken node's crossing with
   its right neighbour (linear interpolation), refined in x and y by the
   parabola through the most advanced row and its neighbours (as
   ``dynfrac.diagnostics.tip.locate_tip``).

Branches are assumed to run forward (|angle| < 90° from +x), as in every
tip-splitting the paper shows.

From a tip path instead of a field: ``branch_switch_x`` finds where the leading front jumped to another
branch (a sideways move between two rows that no continuous tip makes).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage


@dataclass(frozen=True, eq=False)
class BranchTip:
    """One branch of the crack (ξ).

    x, y: its tip (most advanced point of the φ = ½ contour, sub-grid).
    split_x, split_y: where it separated from its parent (nan for an unsplit crack).
    generation: number of splits between the parent crack and this branch (0: no split).
    centerline_x, centerline_y: centreline samples (one per column) from its split (or from the
      crack's left end) to the tip.
    path_x, path_y: centreline from the crack's left end through every ancestor to the tip.
    splits: split points ((x, y), …) along the path, oldest first.
    lineage: ids of the tree segments from the root to this branch (for grouping siblings).
    """

    x: float
    y: float
    split_x: float
    split_y: float
    generation: int
    centerline_x: np.ndarray = field(repr=False)
    centerline_y: np.ndarray = field(repr=False)
    path_x: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    path_y: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    splits: tuple = field(repr=False, default=())
    lineage: tuple = field(repr=False, default=())

    @property
    def length(self) -> float:
        """Extent along x from the split (or the crack's start) to the tip."""
        x_start = self.split_x if np.isfinite(self.split_x) else (self.centerline_x[0] if self.centerline_x.size
                                                                  else self.x)
        return float(self.x - x_start)


class _Seg:
    __slots__ = ("id", "parent", "cols", "runs", "lo", "hi", "children", "merged", "split_col", "pruned")

    def __init__(self, sid, parent, split_col):
        self.id, self.parent, self.split_col = sid, parent, split_col
        self.cols, self.runs, self.lo, self.hi = [], [], [], []
        self.children, self.merged, self.pruned = [], False, False


def _runs(col_mask: np.ndarray):
    """Inclusive (start, end) row indices of the True runs of a 1-D mask."""
    d = np.diff(np.concatenate(([0], col_mask.view(np.int8), [0])))
    starts = np.nonzero(d == 1)[0]
    ends = np.nonzero(d == -1)[0] - 1
    return list(zip(starts.tolist(), ends.tolist()))


def _crossing(p_in: float, p_out: float, level: float) -> float:
    """Fraction of a cell from a broken node (p_in < level) to an intact one where φ = level."""
    if p_out == p_in:
        return 0.5
    return float(min(max((level - p_in) / (p_out - p_in), 0.0), 1.0))


def _interval(phi_col: np.ndarray, a: int, b: int, level: float):
    """Sub-grid (lower, upper) row positions where φ crosses level at the ends of run [a, b]."""
    n = phi_col.size
    lo = a - _crossing(phi_col[a], phi_col[a - 1], level) if a > 0 else float(a)
    hi = b + _crossing(phi_col[b], phi_col[b + 1], level) if b < n - 1 else float(b)
    return lo, hi


def _touch(r1, r2) -> bool:
    return r2[0] <= r1[1] + 1 and r1[0] <= r2[1] + 1


def _build_segments(phi: np.ndarray, mask: np.ndarray, level: float):
    cols = np.nonzero(mask.any(axis=0))[0]
    segs: list[_Seg] = []
    active: list[_Seg] = []
    for i in range(int(cols[0]), int(cols[-1]) + 1):
        runs = _runs(mask[:, i])
        seg_runs = {s.id: [k for k, r in enumerate(runs) if _touch(s.runs[-1], r)] for s in active}
        run_segs = {k: [s for s in active if k in seg_runs[s.id]] for k in range(len(runs))}
        new_active: list[_Seg] = []
        continued = set()
        for k, r in enumerate(runs):
            owners = run_segs[k]
            if len(owners) == 1 and len(seg_runs[owners[0].id]) == 1:
                s = owners[0]
                continued.add(s.id)
            elif len(owners) == 0:
                s = _Seg(len(segs), None, i)
                segs.append(s)
            elif len(owners) == 1:  # a split: owner continues into several runs
                parent = owners[0]
                s = _Seg(len(segs), parent.id, i)
                parent.children.append(s.id)
                segs.append(s)
            else:  # a merge: continue as a child of the longest owner
                parent = max(owners, key=lambda o: len(o.cols))
                for o in owners:
                    if o is not parent:
                        o.merged = True
                s = _Seg(len(segs), parent.id, i)
                parent.children.append(s.id)
                segs.append(s)
            lo, hi = _interval(phi[:, i], r[0], r[1], level)
            s.cols.append(i)
            s.runs.append(r)
            s.lo.append(lo)
            s.hi.append(hi)
            new_active.append(s)
        active = new_active
    return segs


def _absorb(parent: _Seg, child: _Seg, segs):
    parent.cols += child.cols
    parent.runs += child.runs
    parent.lo += child.lo
    parent.hi += child.hi
    parent.children = list(child.children)
    for c in parent.children:
        segs[c].parent = parent.id
    parent.merged = child.merged
    child.pruned = True


def _tip_of(seg: _Seg, phi: np.ndarray, level: float, ncols: int = 8):
    """Most advanced φ = level point of a segment's last columns, in (column, row) index units."""
    ny, nx = phi.shape
    last = {}
    for i, (a, b) in zip(seg.cols[-ncols:], seg.runs[-ncols:]):
        for j in range(a, b + 1):
            last[j] = max(last.get(j, -1), i)
    fronts = {}
    for j, i in last.items():
        if i >= nx - 1:
            fronts[j] = float(nx - 1)
        else:
            fronts[j] = i + _crossing(phi[j, i], phi[j, i + 1], level)
    j = max(fronts, key=fronts.get)
    xm = fronts[j]
    xv, dy = xm, 0.0
    if (j - 1) in fronts and (j + 1) in fronts:
        a, c = fronts[j - 1], fronts[j + 1]
        curv = a - 2.0 * xm + c
        if curv < 0.0:
            dy = min(max(0.5 * (a - c) / curv, -0.5), 0.5)
            xv = xm - 0.25 * (a - c) * dy
    return xv, j + dy


def _tip_col(seg: _Seg, phi, level):
    return _tip_of(seg, phi, level)[0]


def _prune(segs, phi, level, min_cols: float):
    changed = True
    while changed:
        changed = False
        for s in segs:
            if s.pruned or not s.children:
                continue
            kids = [segs[c] for c in s.children if not segs[c].pruned]
            if any(k.children for k in kids):
                continue  # prune bottom-up
            lengths = {k.id: _tip_col(k, phi, level) - k.split_col for k in kids}
            long = [k for k in kids if lengths[k.id] >= min_cols or k.merged]
            short = [k for k in kids if k not in long]
            if len(long) >= 2 and not short:
                continue
            for k in short:
                k.pruned = True
            if len(long) >= 2:
                s.children = [k.id for k in long]
            elif len(long) == 1:
                _absorb(s, long[0], segs)
            elif short:
                best = max(short, key=lambda k: _tip_col(k, phi, level))
                best.pruned = False
                _absorb(s, best, segs)
            changed = True


def find_branches(phi: np.ndarray, spacing: float, x0: float = 0.0, y0: float = 0.0, *, level: float = 0.5,
                  min_length: float = 1.0, component: str = "largest") -> list[BranchTip]:
    """Branches of the crack in ``phi`` (see the module docstring).

    Args:
      phi: phase field (ny, nx); spacing: Δ (ξ); x0, y0: coordinates of node (0, 0) (ξ).
      level: contour level (½). min_length: branches shorter than this (ξ, along x) are pruned.
      component: "largest" (the parent crack) or "all" (every broken component, e.g. a daughter
        crack nucleated ahead of the tip).

    Returns the branch tips, ordered by y (lowest first). An unsplit crack gives one entry
    (generation 0, split at nan); an intact field gives [].
    """
    phi = np.asarray(phi, dtype=float)
    broken = phi < level
    if not broken.any():
        return []
    lab, n = ndimage.label(broken, structure=np.ones((3, 3), dtype=int))
    sizes = ndimage.sum_labels(np.ones_like(lab), lab, index=np.arange(1, n + 1))
    if component == "largest":
        labels = [int(np.argmax(sizes)) + 1]
    elif component == "all":
        labels = list(range(1, n + 1))
    else:
        raise ValueError(f"find_branches: component must be 'largest' or 'all', got {component!r}")
    def centre(seg):
        xs = x0 + spacing * np.asarray(seg.cols, dtype=float)
        ys = y0 + spacing * 0.5 * (np.asarray(seg.lo) + np.asarray(seg.hi))
        return xs, ys

    out: list[BranchTip] = []
    for L in labels:
        mask = lab == L
        segs = _build_segments(phi, mask, level)
        _prune(segs, phi, level, min_length / spacing)
        for s in segs:
            if s.pruned or s.children or s.merged:
                continue
            cx, cy = _tip_of(s, phi, level)
            chain = [s]
            while chain[-1].parent is not None:
                chain.append(segs[chain[-1].parent])
            chain.reverse()
            parts = [centre(c) for c in chain]
            splits = tuple((float(px[-1]), float(py[-1])) for px, py in parts[:-1])
            xs, ys = parts[-1]
            sx, sy = splits[-1] if splits else (float("nan"), float("nan"))
            out.append(BranchTip(x0 + spacing * cx, y0 + spacing * cy, sx, sy, len(chain) - 1, xs, ys,
                                 np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
                                 splits, tuple((L, c.id) for c in chain)))
    out.sort(key=lambda b: b.y)
    return out


@dataclass(frozen=True, eq=False)
class SplitInfo:
    """Tip-splitting summary of one φ snapshot (ξ, degrees).

    split: two or more branches found. n_branches: number of branch tips.
    split_x, split_y: the first (most backward) split point; nan if none.
    vertex_x, vertex_y: intersection of the two fitted branch lines (the geometric junction); nan if none.
    half_angle: half the angle between the two branches of the first split; nan if not measurable.
    angles: signed angles of those two branches relative to the parent direction (lower, upper).
    symmetric: |angle_upper + angle_lower| ≤ symmetry_tol.
    branches: all branch tips.
    """

    split: bool
    n_branches: int
    split_x: float
    split_y: float
    half_angle: float
    angles: tuple
    symmetric: bool
    vertex_x: float
    vertex_y: float
    branches: list = field(repr=False, default_factory=list)


def _direction(xs, ys, sx, sy):
    """Unit direction (pointing away from (sx, sy)) of the total-least-squares line through the points."""
    P = np.column_stack([xs, ys])
    c = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - c, full_matrices=False)
    d = vt[0]
    if np.dot(c - np.array([sx, sy]), d) < 0:
        d = -d
    return d, c


def _angle_deg(d, ref):
    return float(np.degrees(np.arctan2(ref[0] * d[1] - ref[1] * d[0], ref[0] * d[0] + ref[1] * d[1])))


def split_info(phi: np.ndarray, spacing: float, x0: float = 0.0, y0: float = 0.0, *,
               window: tuple[float, float] = (5.0, 30.0), level: float = 0.5, min_length: float = 1.0,
               symmetry_tol: float = 4.0, min_points: int = 5) -> SplitInfo:
    """Detect tip-splitting and measure the splitting angle (see ``branch_half_angle``)."""
    br = find_branches(phi, spacing, x0, y0, level=level, min_length=min_length)
    nan = float("nan")
    kids = [b for b in br if b.generation >= 1]
    if not kids:
        return SplitInfo(False, len(br), nan, nan, nan, (), False, nan, nan, br)
    # the first split: the most backward split point of any branch's ancestry
    first = min(kids, key=lambda b: b.splits[0][0])
    sx, sy = first.splits[0]
    root = first.lineage[0]
    # descendants of that split, grouped by the child segment of the split they pass through;
    # per group, the most advanced tip
    groups: dict = {}
    for b in kids:
        if b.lineage[0] != root:
            continue
        key = b.lineage[1]
        if key not in groups or b.x > groups[key].x:
            groups[key] = b
    if len(groups) < 2:
        return SplitInfo(True, len(br), sx, sy, nan, (), False, nan, nan, br)
    pair = sorted(groups.values(), key=lambda b: b.x, reverse=True)[:2]
    pair.sort(key=lambda b: b.y)
    w0, w1 = window
    dirs, cents = [], []
    for b in pair:
        after = b.path_x > sx
        xs, ys = b.path_x[after], b.path_y[after]
        r = np.hypot(xs - sx, ys - sy)
        m = (r >= w0) & (r <= w1)
        if m.sum() < min_points:
            return SplitInfo(True, len(br), sx, sy, nan, (), False, nan, nan, br)
        d, c = _direction(xs[m], ys[m], sx, sy)
        dirs.append(d)
        cents.append(c)
    # parent direction: its centreline within the window behind the split, else +x
    par_x, par_y = first.path_x, first.path_y
    r = np.hypot(par_x - sx, par_y - sy)
    m = (r >= w0) & (r <= w1) & (par_x <= sx)
    ref = np.array([1.0, 0.0])
    if m.sum() >= min_points:
        d, _ = _direction(par_x[m], par_y[m], sx + 1.0, sy)
        ref = -d if d[0] < 0 else d
    a_lo, a_hi = _angle_deg(dirs[0], ref), _angle_deg(dirs[1], ref)
    half = 0.5 * (a_hi - a_lo)
    sym = abs(a_hi + a_lo) <= symmetry_tol
    # vertex: intersection of the two fitted lines c_k + t d_k
    M = np.column_stack([dirs[0], -dirs[1]])
    vx = vy = nan
    if abs(np.linalg.det(M)) > 1e-12:
        t = np.linalg.solve(M, cents[1] - cents[0])
        vx, vy = (cents[0] + t[0] * dirs[0]).tolist()
    return SplitInfo(True, len(br), sx, sy, half, (a_lo, a_hi), bool(sym), vx, vy, br)


def snapshot_split(phi, setup, x0: float) -> SplitInfo:
    """``split_info`` of a φ snapshot (ny, nx) whose column 0 is at ``x0`` (ξ), as the run and the analysis
    read it: the part ``setup.analysis_window`` gives (the whole strip, or the centred crack's right half
    only, x ≥ x_centre; branches run in +x). ``setup``: the run's ``dynfrac.setups.Setup``."""
    phi, x0 = setup.analysis_window(phi, x0)
    return split_info(phi, setup.grid.spacing, x0, setup.y0)


def branch_half_angle(phi: np.ndarray, spacing: float, window: tuple[float, float] = (5.0, 30.0), *,
                      x0: float = 0.0, y0: float = 0.0, level: float = 0.5, min_length: float = 1.0,
                      symmetry_tol: float = 4.0) -> tuple[float, bool, tuple]:
    """Half-angle of a tip-split crack, whether the split is symmetric, and each branch's angle.

    The two branches of the first split are fitted by straight lines (total least squares of their
    centrelines) over the points at distance r ∈ ``window`` (ξ) from the split point — choose
    ``window`` much larger than ξ (and ℓ) and smaller than H, as the paper does. Angles are signed,
    counter-clockwise, relative to the parent crack's direction (fitted over the same window behind the
    split; +x if the parent is shorter). half_angle = (θ_upper − θ_lower)/2; symmetric when
    |θ_upper + θ_lower| ≤ ``symmetry_tol`` degrees.

    Returns (nan, False, ()) when there is no split or a branch has too few points in the window.
    """
    info = split_info(phi, spacing, x0, y0, window=window, level=level, min_length=min_length,
                      symmetry_tol=symmetry_tol)
    return info.half_angle, info.symmetric, info.angles


def branch_switch_x(ts: dict, c_d: float, min_jump: float = 2.0) -> float:
    """x_tip (ξ, lab frame) at the first row where y_tip jumps by more than max(min_jump, 3 c_d Δt_row)
    from the previous row — a move no continuous tip makes, i.e. the leading front has switched to another
    branch; nan when none."""
    t, y, x = (np.asarray(ts[k], float) for k in ("t", "y_tip", "x_tip"))
    ok = np.isfinite(t) & np.isfinite(y) & np.isfinite(x)
    t, y, x = t[ok], y[ok], x[ok]
    if t.size < 2:
        return float("nan")
    jump = np.abs(np.diff(y)) > np.maximum(min_jump, 3.0 * c_d * np.diff(t))
    k = np.nonzero(jump)[0]
    return float(x[k[0] + 1]) if k.size else float("nan")
