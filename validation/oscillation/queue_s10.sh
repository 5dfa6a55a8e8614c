#!/usr/bin/env bash
# Session 10, two cores, one run each (issue 12, ell = 0 at the paper's box W = H = 200xi):
#  A: W/G0 = 1.30 at g_delta = 1e-2 -- between 1.28 (straight to d/H = 4) and 1.32 (growing deviation, tip-split at
#     d/H = 4.2): is there a saturated oscillation at the transition? To d/H = 6 or 30xi past a split. Then issue 12
#     item 6 at H = 200xi: the modified set's slow crack at W = Gamma0 (g_delta = 1e-3, to t = 600 or d/H = 3).
#  B: W/G0 = 1.32 at g_delta = 1e-3 (the paper's trend: a smaller g_delta pushes the split to higher speed and lets
#     the oscillation through) -- to d/H = 6, 30xi past a split, or the deadline (checkpointed, resumable).
#   Usage: queue_s10.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
CFG=validation/reproductions/long/ell0-oscillation-W1.16.toml
. validation/oscillation/queue_lib.sh
( run ell0_H200_W1.30 $CFG --set grid.height=200 --set grid.width=200 --set model.g_delta=0.01 --set run.max_distance=6 \
      --set run.stop_after_split=30 --set output.fields_every=40 --set loading.w_over_gamma0=1.30
  run ell0_H200_W1.0_slow $CFG --set grid.height=200 --set grid.width=200 --set loading.w_over_gamma0=1.0 \
      --set run.max_distance=3 --set run.max_time=600 --set output.fields_every=40 ) &
( run ell0_H200_W1.32_gd1e-3 $CFG --set grid.height=200 --set grid.width=200 --set model.g_delta=0.001 \
      --set run.max_distance=6 --set run.stop_after_split=30 --set output.fields_every=40 --set loading.w_over_gamma0=1.32 ) &
wait
