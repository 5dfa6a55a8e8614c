#!/usr/bin/env bash
# Session-7 queue (one core each, the package frozen on PYTHONPATH): does g_delta decide between the KKL
# oscillation and the tip-split? The paper's Fig. 8a has larger g_delta turning oscillations into tip-splits;
# every KKL run so far used g_delta = 1e-2. Loads that tip-split at 1e-2, rerun at 1e-3 (auto dt, ~3x smaller):
#   core A: H = 100xi (W = 200xi) at W/G0 = 2.5 (1e-2: tip-split after ~2 growing cycles), then H = 100xi at 2.35
#   core B: H = 60xi (W = 120xi) at 2.65 and 2.8 (1e-2: tip-split), then 2.5 (1e-2: oscillating, A = 0.75xi).
# Usage: validation/oscillation/queue_s7.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
common=(--set run.max_distance=4 --set run.stop_after_split=30 --set output.fields_every=40 --set model.g_delta=1e-3)
( run kkl_H100_W2.5_gd1e-3 $KKL --set grid.height=100 --set grid.width=200 "${common[@]}" --set loading.w_over_gamma0=2.5
  run kkl_H100_W2.35_gd1e-3 $KKL --set grid.height=100 --set grid.width=200 "${common[@]}" --set loading.w_over_gamma0=2.35 ) &
( run kkl_H60_W2.8_gd1e-3 $KKL --set grid.height=60 --set grid.width=120 "${common[@]}" --set loading.w_over_gamma0=2.8
  run kkl_H60_W2.65_gd1e-3 $KKL --set grid.height=60 --set grid.width=120 "${common[@]}" --set loading.w_over_gamma0=2.65
  run kkl_H60_W2.5_gd1e-3 $KKL --set grid.height=60 --set grid.width=120 "${common[@]}" --set loading.w_over_gamma0=2.5 ) &
wait
