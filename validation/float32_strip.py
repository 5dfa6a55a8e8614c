"""float32 against float64 on the default strip: the tip history (issue 6, float32 item).

    python validation/float32_strip.py [--runs DIR]   # runs both if absent (≈ 3 min each, 1 core) → float32.json

Both runs are the embedded default (`dynfrac run`, H = 40ξ, W = 80ξ, 𝒲/Γ0 = 2, to d/H = 1.5) with
run.threads = 1, one with run.dtype = float32. Compares x_tip, y_tip, v row by row (every 100 steps).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=Path("/tmp/dynfrac-validation/float32"))
    a = ap.parse_args(argv)
    from dynfrac.io import read_timeseries

    out = {}
    for dtype in ("float64", "float32"):
        d = a.runs / dtype
        if not (d / "summary.json").is_file():
            subprocess.run([sys.executable, "-m", "dynfrac", "run", "--out", str(d), "--quiet", "--set", "run.threads=1",
                            "--set", f"run.dtype={dtype}", "--set", "output.fields_every=20"], check=True)
        out[dtype] = (read_timeseries(d / "timeseries.csv"), json.loads((d / "summary.json").read_text()))
    (a64, s64), (a32, s32) = out["float64"], out["float32"]
    n = min(len(a64["step"]), len(a32["step"]))
    assert np.array_equal(a64["step"][:n], a32["step"][:n])
    res = {"rows": n, "steps": int(a64["step"][n - 1])}
    for k in ("x_tip", "y_tip", "v"):
        dif = np.abs(np.asarray(a64[k][:n], float) - np.asarray(a32[k][:n], float))
        res[f"max_abs_diff_{k}"] = float(np.nanmax(dif))
        res[f"mean_abs_diff_{k}"] = float(np.nanmean(dif))
    res["v_max"] = {"float64": s64["v_max"], "float32": s32["v_max"]}
    res["final_x_tip"] = {"float64": s64["x_tip"], "float32": s32["x_tip"]}
    res["E_total_final"] = {"float64": float(a64["E_total"][n - 1]), "float32": float(a32["E_total"][n - 1])}
    for k, v in res.items():
        print(k, v)
    (HERE / "float32.json").write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
