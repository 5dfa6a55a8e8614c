"""The crack state of a run: the four states of the paper's Fig. 7c–f.

``classify(path_analysis, split_info)`` combines the oscillation analysis of the
tip path (``dynfrac.diagnostics.oscillation.analyze_path``) with the
tip-splitting detection (``dynfrac.diagnostics.branches.split_info`` or
``find_branches``):

- "straight": no split, path not oscillating;
- "oscillatory": no split, path oscillating;
- "tip-split": split, and the path did not oscillate before the split
  (the straight → tip-split state, Fig. 7f);
- "tip-split-after-oscillation": split, preceded by an oscillation (Fig. 7e):
  the oscillating run starts before the split point and at least
  ``min_cycles_before_split`` of its full cycles end at or before it.

Pass the path of the parent tip *before* the split when it is known; cycles
after the split point are ignored either way. Lengths in ξ.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .branches import BranchTip, SplitInfo
from .oscillation import PathAnalysis

STATES = ("straight", "oscillatory", "tip-split", "tip-split-after-oscillation")


def _split_summary(split) -> dict:
    nan = float("nan")
    if split is None or split is False:
        return {"split": False, "split_x": nan, "n_branches": 1 if split is False else 0, "half_angle": nan,
                "symmetric": None, "angles": ()}
    if split is True:
        return {"split": True, "split_x": nan, "n_branches": 2, "half_angle": nan, "symmetric": None,
                "angles": ()}
    if isinstance(split, SplitInfo):
        return {"split": bool(split.split), "split_x": float(split.split_x), "n_branches": int(split.n_branches),
                "half_angle": float(split.half_angle), "symmetric": bool(split.symmetric) if split.split else None,
                "angles": tuple(split.angles)}
    if isinstance(split, Sequence) and all(isinstance(b, BranchTip) for b in split):
        kids = [b for b in split if b.generation >= 1]
        sx = min((b.splits[0][0] for b in kids), default=nan)
        return {"split": len(split) >= 2 and bool(kids), "split_x": float(sx), "n_branches": len(split),
                "half_angle": nan, "symmetric": None, "angles": ()}
    if isinstance(split, (float, int)) and not isinstance(split, bool):
        # the split x alone (nan: no split)
        return {"split": bool(np.isfinite(split)), "split_x": float(split), "n_branches": 2 if np.isfinite(split)
                else 1, "half_angle": nan, "symmetric": None, "angles": ()}
    raise TypeError(f"classify: split_info must be a SplitInfo, a list of BranchTip, a bool, a split x or None, "
                    f"got {type(split).__name__}")


def classify(path_analysis: PathAnalysis, split_info=None, *, min_cycles_before_split: int = 1
             ) -> tuple[str, dict]:
    """The crack state and the quantities behind it.

    Args:
      path_analysis: ``analyze_path`` of the (parent) tip path.
      split_info: a ``SplitInfo`` (preferred), the list from ``find_branches``, a bool, the split x
        (nan for none) or None (no split information: treated as not split).
      min_cycles_before_split: full oscillating cycles that must end before the split point for
        "tip-split-after-oscillation". With an unknown split x (a bare ``True``), any oscillation counts.

    Returns (state, quantities): state is one of ``STATES``; quantities holds oscillating, wavelength,
    amplitude, onset_x, n_cycles, split, split_x, n_branches, half_angle, symmetric, angles and
    cycles_before_split.
    """
    s = _split_summary(split_info)
    pa = path_analysis
    q = {
        "oscillating": bool(pa.oscillating),
        "wavelength": pa.wavelength,
        "amplitude": pa.amplitude,
        "onset_x": pa.onset_x,
        "n_cycles": pa.n_cycles,
        **s,
    }
    if s["split"]:
        sx = s["split_x"]
        if np.isfinite(sx):
            before = pa.cycles_before(sx)
            osc_before = pa.oscillating and pa.onset_x < sx and before >= min_cycles_before_split
        else:
            before = pa.n_cycles
            osc_before = pa.oscillating
        q["cycles_before_split"] = int(before)
        state = "tip-split-after-oscillation" if osc_before else "tip-split"
    else:
        q["cycles_before_split"] = int(pa.n_cycles)
        state = "oscillatory" if pa.oscillating else "straight"
    return state, q
