#!/usr/bin/env bash
# Session-6 queue, second part: KKL neo-Hookean H = 150xi (W = 300xi) at W/G0 = 2.3 and 1.95, the edges of the
# window found there (2.1 oscillates, 2.5 tip-splits). Usage: validation/oscillation/queue_s6b.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
( run kkl_H150_W2.3 $KKL --set grid.height=150 --set grid.width=300 --set run.max_distance=4 --set run.stop_after_split=30 --set output.fields_every=40 --set loading.w_over_gamma0=2.3 ) &
( run kkl_H150_W1.95 $KKL --set grid.height=150 --set grid.width=300 --set run.max_distance=4 --set run.stop_after_split=30 --set output.fields_every=40 --set loading.w_over_gamma0=1.95 ) &
wait
