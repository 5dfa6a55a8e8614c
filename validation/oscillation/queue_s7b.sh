#!/usr/bin/env bash
# Session-7: the paper's Fig. 1 box on the CPU, KKL neo-Hookean H = 300xi, W = 600xi (2H, as every KKL run
# here), W/G0 = 2.5, g_delta = 1e-2, auto dt, treadmill, to d/H = 4 or 30xi past a split. Started on one core
# beside the g_delta queue (queue_s7.sh), continued on both (resume with run.threads = 2) once that ended.
#   Usage: queue_s7b.sh DEADLINE_EPOCH ROOT [resume]
set -u
DEADLINE=$1; ROOT=$2
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
if [ "${3:-}" = resume ]; then
  l=$(left); echo "$(date -u +%T) resume kkl_H300_W2.5 on 2 threads (limit ${l}s)"
  dynfrac run --resume "$ROOT/kkl_H300_W2.5" --set run.threads=2 --set run.wall_clock_limit=$l >> "$ROOT/kkl_H300_W2.5.log" 2>&1
  echo "$(date -u +%T) end kkl_H300_W2.5 rc=$?"
else
  run kkl_H300_W2.5 $KKL --set grid.height=300 --set grid.width=600 --set run.max_distance=4 --set run.stop_after_split=30 \
      --set output.fields_every=80 --set loading.w_over_gamma0=2.5
fi
