#!/usr/bin/env bash
# Session 9, one core, after the H = 300xi run: (a) the float32 suspect of issue 12 item 4 (never tried): the
# ell = 0 H = 60xi strip at W/Gamma0 = 1.16 (straight in float64, v 0.912) and 1.6 (tip-split at x = 216xi in
# float64) with run.dtype = float32; (b) issue 12 item 6, the low-speed Gamma(v) of the modified set by strip size:
# slow steady cracks at W/Gamma0 = 0.9 and 1.0 in the ell = 0 strips of H = 60 and 100xi (a steady crack in the
# treadmill strip consumes the strip's energy density: Gamma(v_end) = W).
#   Usage: queue_s9d.sh DEADLINE_EPOCH ROOT [PID to wait for]
set -u
DEADLINE=$1; ROOT=$2
CFG=validation/reproductions/long/ell0-oscillation-W1.16.toml
. validation/oscillation/queue_lib.sh
if [ -n "${3:-}" ]; then while kill -0 "$3" 2>/dev/null; do sleep 15; done; fi
run ell0_H60_f32 $CFG --set grid.height=60 --set grid.width=60 --set run.dtype=float32 --set run.max_distance=5 \
    --set output.fields_every=20
run ell0_H60_W1.6_f32 $CFG --set grid.height=60 --set grid.width=60 --set loading.w_over_gamma0=1.6 \
    --set run.dtype=float32 --set run.max_distance=5 --set run.stop_after_split=30 --set output.fields_every=20
for H in 60 100; do for W in 1.0 0.9; do
  run ell0_H${H}_W${W}_slow $CFG --set grid.height=$H --set grid.width=$H --set loading.w_over_gamma0=$W \
      --set run.max_distance=3 --set run.max_time=600 --set output.fields_every=40
done; done
