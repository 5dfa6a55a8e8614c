#!/usr/bin/env bash
# Session 8: the paper's Fig. 1c box on the CPU, KKL neo-Hookean H = 300xi, W = 600xi (2H, as the 2.5 run of
# session 7), W/G0 = 3.0 (the paper: oscillates, then tip-splits), g_delta = 1e-2, auto dt, treadmill, to
# d/H = 4 or 30xi past a split, on both cores (run.threads = 2).
#   Usage: queue_s8.sh DEADLINE_EPOCH ROOT [resume]
set -u
DEADLINE=$1; ROOT=$2
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
name=kkl_H300_W3.0
if [ "${3:-}" = resume ]; then
  l=$(left); echo "$(date -u +%T) resume $name on 2 threads (limit ${l}s)"
  dynfrac run --resume "$ROOT/$name" --set run.threads=2 --set run.wall_clock_limit=$l >> "$ROOT/$name.log" 2>&1
  echo "$(date -u +%T) end $name rc=$?"
else
  run $name $KKL --set grid.height=300 --set grid.width=600 --set run.max_distance=4 --set run.stop_after_split=30 \
      --set output.fields_every=80 --set loading.w_over_gamma0=3.0 --set run.threads=2
fi
