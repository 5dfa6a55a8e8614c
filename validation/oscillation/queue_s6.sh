#!/usr/bin/env bash
# Session-6 queue (one core each, the package of the session's first commit frozen on PYTHONPATH):
#   KKL neo-Hookean at H = 150xi (W = 300xi): W/G0 = 2.5 (the size-scan row: 60 osc, 80 osc, 100 split) and
#   2.1 (the window, which moved from 2.35-2.5 at H = 60 to 2.2 at H = 100).
# Usage: validation/oscillation/queue_s6.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
( run kkl_H150_W2.5 $KKL --set grid.height=150 --set grid.width=300 --set run.max_distance=4 --set run.stop_after_split=30 --set output.fields_every=40 --set loading.w_over_gamma0=2.5 ) &
( run kkl_H150_W2.1 $KKL --set grid.height=150 --set grid.width=300 --set run.max_distance=4 --set run.stop_after_split=30 --set output.fields_every=40 --set loading.w_over_gamma0=2.1 ) &
wait
# second part (after 2.1 oscillated and 2.5 tip-split at H = 150xi): the window's edges at this size
#   ( run kkl_H150_W2.3  $KKL ... --set loading.w_over_gamma0=2.3 ) & ( run kkl_H150_W1.95 $KKL ... =1.95 ) &
