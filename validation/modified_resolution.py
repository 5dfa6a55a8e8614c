"""Is the modified set's Γ deficit a lattice effect? The slow centred crack at Δ = 0.2ξ and 0.1ξ (issue 4).

Same case as ``gamma_v.py``'s ``slow_modified`` (linear energy, g = φ⁴, w = 1 − φ, e_c = 0.1, β = 0.28,
g_δ = 10⁻³, 𝒲/Γ0 = 1.1, H = 20ξ, W = 90ξ, seed half-length 20ξ, symmetric start) and its KKL twin, run at
two grid spacings (dt = 8·10⁻⁴ at Δ = 0.2ξ; 4·10⁻⁴ at 0.1ξ, inside the diffusion limit Δ²/(4χκ)).
Records Γ_E/Γ0 (energy consumed per unit crack growth, global), the J-integral Γ_Jc/Γ0 (b = 9ξ) and, on the
final checkpoint, the wake's minimum φ and phase-field energy per unit length
Σ_y [κ/2 (∂_yφ)² + w(φ) e_c] Δ / Γ0 at 6ξ and 12ξ behind the right tip.

    python validation/modified_resolution.py     # → validation/modified_resolution.json (~15 min, 1 core)
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

from gamma_v import RUNS, case_doc, run_case  # noqa: E402


def wake(run_dir: Path, params, spacing: float, behind: float) -> dict:
    from dynfrac.io import load_latest_checkpoint

    ck = load_latest_checkpoint(run_dir / "checkpoints")
    s = ck.state
    x0 = float(s.extra.get("x0", 0.0))
    x_tip = float(s.extra["x_tip"])
    i = int(round((x_tip - behind - x0) / spacing))
    phi = s.phi[:, i].astype(np.float64)
    w = params.physics.degradation.fn.py_func(phi)[2]
    e = 0.5 * params.kappa * float(np.sum(np.diff(phi) ** 2)) / spacing + float(np.sum(w)) * params.ec * spacing
    return {"behind": behind, "phi_min": float(phi.min()), "energy_over_Gamma0": e / params.Gamma0}


def main() -> int:
    from dynfrac.io import config_from_dict

    out = {}
    for deg in ("modified", "kkl"):
        for spacing, dt in ((0.2, 8e-4), (0.1, 4e-4)):
            name = f"resolution_{deg}_d{spacing:g}"
            doc = case_doc(deg, 0.28, 1.1, 90.0, 0.0)
            doc["grid"]["spacing"] = spacing
            doc["time"] = {"dt": dt}
            doc["output"]["timeseries_every"] = int(round(250 * 8e-4 / dt))  # every 0.2 ξ/c_s
            doc["output"]["checkpoint_every"] = 1_000_000
            r = run_case(name, doc, RUNS)
            params = config_from_dict(doc).model_params()
            g = r["summary"]["analysis"]["gamma"]
            rec = {"degradation": deg, "spacing": spacing, "dt": dt, "wall_s": r["wall"],
                   "v_max": r["summary"]["analysis"]["tip_series"]["v_max"],
                   "agreement": g["agreement"], "bins": g["bins"],
                   "wake": [wake(RUNS / name, params, spacing, b) for b in (6.0, 12.0)]}
            ag = g["agreement"]
            print(f"{name}: v_max {rec['v_max']:.3f}; Γ_Jc/Γ_E {ag.get('mean_Gamma_Jc_over_Gamma_E')}; "
                  f"wake {rec['wake']}", flush=True)
            out[name] = rec
    from dynfrac.analysis import json_safe

    (HERE / "modified_resolution.json").write_text(json.dumps(json_safe(out), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
