#!/usr/bin/env bash
# Session 11 (end), two cores: the size question for the g_delta = 1e-3 ell = 0 window found at H = 200xi
# (1.28-1.32 oscillate, then split): W = H = 100xi at W/G0 = 1.25 and 1.30, to d/H = 8 or 70xi past a split.
#   Usage: queue_s11b.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
CFG=validation/reproductions/long/ell0-oscillation-W1.16.toml
. validation/oscillation/queue_lib.sh
common=(--set grid.height=100 --set grid.width=100 --set model.g_delta=0.001 --set run.max_distance=8
        --set run.stop_after_split=70 --set output.fields_every=40)
run ell0_H100_W1.25_gd1e-3 $CFG "${common[@]}" --set loading.w_over_gamma0=1.25 &
run ell0_H100_W1.30_gd1e-3 $CFG "${common[@]}" --set loading.w_over_gamma0=1.30 &
wait
