"""A propagating crack against a known answer, in the default suite (issue 15 item 5).

The ℓ = 0 strip of ``validation/known_answer/known_answer.json`` (linear energy, KKL, β = 0.28, g_δ = 10⁻²,
H = 16ξ, W = 32ξ, 𝒲/Γ0 = 1.2, treadmill) runs at ``time.dt = "auto"`` until the crack has travelled 6H;
its speed over 3H–6H of travel (least-squares slope of the crack position; the crack has left its start-up
but still accelerates slowly, 0.889 → 0.904 c_s across the window) must equal the speed measured once with the
paper's scheme (Δt = 8·10⁻⁴, one φ step, 17.8 × more steps: 0.89793 c_s) within the tolerance recorded there
(0.005 c_s; auto − paper Δt = −3.5·10⁻⁴ c_s), and stay below the Rayleigh speed c_R = 0.9325c_s of the linear
material. The reference's energy books close to 0.1 % (validation/known_answer/README.md).
Γ(v) is nearly flat at β = 0.28, so the speed is sensitive to the model's energy balance (validation/mutation.md
lists the deliberate bugs run against this test alone).
"""
from __future__ import annotations

import importlib.util
import json
import time
from pathlib import Path

import numpy as np

from dynfrac.io import config_from_dict, read_timeseries
from dynfrac.simulation import Simulation

HERE = Path(__file__).resolve()
KA_DIR = HERE.parents[2] / "validation" / "known_answer"
KA = json.loads((KA_DIR / "known_answer.json").read_text())


def _ka_module():
    spec = importlib.util.spec_from_file_location("_known_answer", KA_DIR / "known_answer.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_small_strip_crack_speed_is_the_paper_dt_reference(tmp_path):
    ka = _ka_module()
    doc = ka.variant("auto")
    assert doc == KA["config"]["auto"]  # the recorded configuration is the one run here
    t0 = time.time()
    Simulation(config_from_dict(doc), tmp_path / "run", log=lambda m: None).run()
    wall = time.time() - t0
    ts = read_timeseries(tmp_path / "run" / "timeseries.csv")
    H = doc["grid"]["height"]
    X = np.asarray(ts["x_tip"], float)  # fixed frame (treadmill offset included)
    assert X[-1] - X[0] >= ka.WINDOW_TO * H - 1.0  # the crack ran the whole window
    v, rows, rms = ka.steady_speed(ts, H)
    ref = KA["reference"]
    assert rows >= 20 and rms < 0.5, (rows, rms)
    assert abs(v - ref["v"]) <= KA["tolerance"]["v"], (v, ref["v"], KA["tolerance"]["v"])
    assert v < ka.C_R_LINEAR
    # a straight crack on the centre line (no branching, no oscillation at this load)
    assert np.nanmax(np.abs(np.asarray(ts["y_tip"], float))) < 1.0
    print(f"known answer: v = {v:.4f} (reference {ref['v']:.4f} ± {KA['tolerance']['v']}), wall {wall:.1f} s")
