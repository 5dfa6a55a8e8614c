#!/usr/bin/env bash
# Session 11, two cores, one run each (issue 12, ell = 0 at the paper's box W = H = 200xi, g_delta = 1e-3):
#  A: W/G0 = 1.30 and B: W/G0 = 1.28 -- below 1.32, whose g_delta = 1e-3 run oscillated (A ~ 0.7xi, lambda 17.7xi)
#     for ~2 cycles and then tip-split at x = 1066xi. A lower load reaches the onset speed later: does the
#     oscillation last longer (a window) or go straight? To d/H = 8, 70xi past a split (branches >= 60xi long for the half-angle, issue 12 item 6), or the deadline
#     (checkpointed, resumable).
#   Usage: queue_s11.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
CFG=validation/reproductions/long/ell0-oscillation-W1.16.toml
. validation/oscillation/queue_lib.sh
common=(--set grid.height=200 --set grid.width=200 --set model.g_delta=0.001 --set run.max_distance=8
        --set run.stop_after_split=70 --set output.fields_every=40)
run ell0_H200_W1.30_gd1e-3 $CFG "${common[@]}" --set loading.w_over_gamma0=1.30 &
run ell0_H200_W1.28_gd1e-3 $CFG "${common[@]}" --set loading.w_over_gamma0=1.28 &
wait
