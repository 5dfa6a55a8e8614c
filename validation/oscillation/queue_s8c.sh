#!/usr/bin/env bash
# Session 8, after queue_s8b.sh: the ell = 0 H = 100xi element-mass run (straight at d/H = 4) continued to
# d/H = 6.5 (the nodal mass split it at 383 and 449xi of travel for g_delta = 1e-2, 1e-3), and the KKL H = 100xi
# strip at 2.5 with the element mass at g_delta = 1e-3 (at 1e-4 its broken nodes pass the 50 c_s runaway guard).
#   Usage: queue_s8c.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
l=$(left); echo "$(date -u +%T) resume ell0_H100_W1.4_el1e-4 to d/H = 6.5"
dynfrac run --resume "$ROOT/ell0_H100_W1.4_el1e-4" --set run.max_distance=6.5 --set run.threads=1 \
    --set run.wall_clock_limit=$l >> "$ROOT/ell0_H100_W1.4_el1e-4.log" 2>&1
rc=$?; echo "$(date -u +%T) end rc=$rc"
run kkl_H100_W2.5_el1e-3 $KKL --set grid.height=100 --set grid.width=200 --set loading.w_over_gamma0=2.5 \
    --set model.mass=element --set model.g_delta=1e-3 --set run.max_distance=4 --set run.stop_after_split=30 \
    --set output.fields_every=40
