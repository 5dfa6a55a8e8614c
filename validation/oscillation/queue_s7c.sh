#!/usr/bin/env bash
# Session-7: the shortest W (issue 12 item 3). KKL neo-Hookean H = 60xi at W/G0 = 2.5 oscillates at W = 120xi
# (2H, every KKL run here; A = 0.75xi, lambda 17.6-18.6xi, v_c 0.954); the same at W = 90xi (1.5H) and 180xi (3H).
# One core, one after the other.   Usage: queue_s7c.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
for w in 90 180; do
  run kkl_H60_W2.5_W$w $KKL --set grid.height=60 --set grid.width=$w --set run.max_distance=4 --set run.stop_after_split=30 \
      --set output.fields_every=40 --set loading.w_over_gamma0=2.5
done
