"""Known answer for the default suite's propagating-crack test (issue 15 item 5): the steady speed of a small
ℓ = 0 strip, measured once at the paper's time step and recorded in ``known_answer.json``.

    nice -n 5 .venv/bin/python validation/known_answer/known_answer.py --runs /tmp/ka [--run]

``--run`` makes the two runs that are missing under ``--runs`` (``ref``: Δt = 8·10⁻⁴, one φ step — the paper's
scheme; ``auto``: ``time.dt = "auto"`` — what the test runs); then the script measures both and writes
``known_answer.json`` (config, reference speed, tolerance, physical checks). The test
(``tests/run/test_known_answer.py``) reads the config and the numbers from that file.

Steady speed: least-squares slope of the crack position X = x_tip (fixed frame; the treadmill offset is in it)
against t over the rows with X − X_0 ∈ [WINDOW_FROM, WINDOW_TO]·H (the crack has long left its start-up).
Physical checks on the reference: v < c_R = 0.9325 c_s (linear energy, c_d = 2 c_s); steady energy balance
Γ = 𝒲, with Γ = (phase-field energy per unit length in the wake, from the final checkpoint and the set's own
w) + (dissipation rate d(dissipated)/dt over the window)/v.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

C_R_LINEAR = 0.9325  # Rayleigh speed for c_d = 2 c_s (SPEC)
WINDOW_FROM, WINDOW_TO = 3.0, 6.0  # d/H

CONFIG = {
    "model": {"energy": "linear", "degradation": "kkl", "kinetic": "g_delta", "g_delta": 1e-2, "e_c": 0.1,
              "beta": 0.28},
    "grid": {"height": 16.0, "width": 32.0, "spacing": 0.2},
    "loading": {"w_over_gamma0": 1.2},
    "setup": {"noise": 1e-6, "seed": 1},
    "time": {"dt": "auto", "phi_substeps": "auto"},
    "run": {"max_distance": 6.0, "progress": False, "threads": 1},
    "output": {"timeseries_every": 100, "fields_every": 0, "figures": False},
}


def variant(name: str) -> dict:
    doc = json.loads(json.dumps(CONFIG))
    if name == "ref":
        doc["time"] = {"dt": 8e-4, "phi_substeps": 1}
        doc["output"]["timeseries_every"] = 1000
    return doc


def steady_speed(ts: dict, height: float, lo: float = WINDOW_FROM, hi: float = WINDOW_TO):
    """(v, rows, residual rms): LS slope of the crack position X = x_tip (the time series' x_tip is in the strip's
    fixed frame: the treadmill's offset x_offset is already added) over X − X_0 ∈ [lo, hi]·H."""
    t = np.asarray(ts["t"], dtype=float)
    X = np.asarray(ts["x_tip"], dtype=float)
    d = X - X[0]
    m = np.isfinite(X) & (d >= lo * height) & (d <= hi * height)
    A = np.vstack([t[m], np.ones(m.sum())]).T
    (v, c), *_ = np.linalg.lstsq(A, X[m], rcond=None)
    res = X[m] - (v * t[m] + c)
    return float(v), int(m.sum()), float(np.sqrt(np.mean(res ** 2)))


def wake_energy(run: Path, behind: float = 10.0) -> float:
    """Σ_j [½κ((φ_{j+1} − φ_j)/Δ)² + w(φ_j) e_c] Δ on the final checkpoint's column ``behind`` ξ behind the tip
    (μ ξ per unit crack length; KKL w = 1 − 4φ³ + 3φ⁴)."""
    from dynfrac.diagnostics.tip import locate_tip
    from dynfrac.io import list_checkpoints, read_checkpoint

    step, path = list_checkpoints(run / "checkpoints")[-1]
    s, _ = read_checkpoint(path)
    h = CONFIG["grid"]["spacing"]
    ec = CONFIG["model"]["e_c"]
    tip = locate_tip(s.phi, h, 0.0, -0.5 * CONFIG["grid"]["height"])
    i = int(round((tip.x - behind) / h))
    col = s.phi[:, i].astype(float)
    w = 1 - 4 * col ** 3 + 3 * col ** 4
    return float(np.sum(0.5 * 2 * ec * (np.diff(col) / h) ** 2) * h + np.sum(w) * ec * h)


def measure(run: Path) -> dict:
    from dynfrac.io import config_from_dict, read_timeseries
    from dynfrac.model.parameters import uniaxial_energy_density

    ts = read_timeseries(run / "timeseries.csv")
    H = CONFIG["grid"]["height"]
    v, n, rms = steady_speed(ts, H)
    t = np.asarray(ts["t"], float)
    X = np.asarray(ts["x_tip"], float)
    m = (X - X[0] >= WINDOW_FROM * H) & (X - X[0] <= WINDOW_TO * H)
    D = np.asarray(ts["dissipated"], float)
    ddt = float(np.polyfit(t[m], D[m], 1)[0])
    p = config_from_dict(CONFIG).model_params()
    from dynfrac.model.parameters import delta_y_from_load

    dy = delta_y_from_load(p, H, CONFIG["loading"]["w_over_gamma0"])
    W = H * uniaxial_energy_density(p.physics.energy, 2 * dy / H, p.j_min)
    gw = wake_energy(run)
    # the speed over consecutive thirds of the window: is it steady?
    thirds = [steady_speed(ts, H, WINDOW_FROM + k, WINDOW_FROM + k + 1)[0] for k in range(3)]
    return {"v": v, "rows": n, "fit_rms": rms, "v_thirds": thirds, "t_end": float(t[-1]),
            "steps": int(ts["step"][-1]), "W": W, "Gamma0": p.Gamma0, "W_over_Gamma0": W / p.Gamma0,
            "wake_energy": gw, "dissipation_rate": ddt, "Gamma_balance": gw + ddt / v,
            "Gamma_balance_over_W": (gw + ddt / v) / W, "below_c_R": v < C_R_LINEAR}


def run_case(name: str, out: Path) -> float:
    from dynfrac.io import config_from_dict
    from dynfrac.simulation import Simulation

    t0 = time.time()
    Simulation(config_from_dict(variant(name)), out, log=lambda m: None).run()
    return time.time() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", required=True)
    ap.add_argument("--run", action="store_true")
    a = ap.parse_args(argv)
    runs = Path(a.runs)
    walls = {}
    for name in ("ref", "auto"):
        d = runs / name
        if a.run and not (d / "summary.json").exists():
            walls[name] = run_case(name, d)
    res = {name: measure(runs / name) for name in ("ref", "auto")}
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
