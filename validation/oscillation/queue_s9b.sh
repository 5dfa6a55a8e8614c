#!/usr/bin/env bash
# Session 9: the size scan of issue 12 item 2 at its missing point — KKL neo-Hookean, W/Gamma0 = 2.5,
# H = 200xi, W = 400xi (1001 x 2001 nodes), g_delta = 1e-2, auto dt, treadmill, to d/H = 4 or 30xi past a split,
# on one core. (2.5 tip-splits at H = 100 and 150xi and oscillates at 60, 80 and 300xi.)
#   Usage: queue_s9b.sh DEADLINE_EPOCH ROOT [PID to wait for]
set -u
DEADLINE=$1; ROOT=$2
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
if [ -n "${3:-}" ]; then while kill -0 "$3" 2>/dev/null; do sleep 15; done; fi
run kkl_H200_W2.5 $KKL --set grid.height=200 --set grid.width=400 --set run.max_distance=4 --set run.stop_after_split=30 \
    --set output.fields_every=80 --set loading.w_over_gamma0=2.5
