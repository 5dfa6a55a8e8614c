#!/bin/bash
# Issue 6: on a machine with an NVIDIA GPU, the l = 0 modified-model strip (W = H = 200 xi, W/Gamma0 = 1.16)
# run until it has travelled 1000 xi, then its oscillation wavelength and amplitude (paper: lambda ~ 13 xi).
# Usage: bash validation/gpu_oscillation.sh [OUT_DIR]     (not yet run on hardware: no GPU lent so far)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-runs/gpu-ell0-oscillation}"
if [ -f "$out/summary.json" ] || [ -d "$out/checkpoints" ]; then resume=(--resume "$out"); else resume=(validation/reproductions/long/ell0-oscillation-W1.16.toml --out "$out"); fi
dynfrac run "${resume[@]}" --backend cuda --quiet
dynfrac analyze "$out" > /dev/null
python - "$out" <<'PY'
import json, sys
s = json.load(open(f"{sys.argv[1]}/summary.json"))
a, p = s["analysis"], s["analysis"]["path"]
print(f"state {a['state']}; lambda = {p['wavelength']} xi (paper ~13); A = {p['amplitude']} xi; v_c = {p['v_c']} c_s; "
      f"v_max = {s['v_max']:.3f}; d/H = {s['d_over_H']:.2f}; {s['node_steps_per_second']:.3g} node-steps/s")
PY
