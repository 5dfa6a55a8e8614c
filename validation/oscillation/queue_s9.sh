#!/usr/bin/env bash
# Session 9: the paper's Fig. 1 box at W/Gamma0 = 2.5 (KKL neo-Hookean, H = 300xi, W = 600xi), continued
# from its session-8 checkpoint at d/H = 3.0 to d/H = 4 on one thread.
#   Usage: queue_s9.sh DEADLINE_EPOCH ROOT   (ROOT holds kkl_H300_W2.5)
set -u
DEADLINE=$1; ROOT=$2
source "$(dirname "$0")/queue_lib.sh"
l=$(left); echo "$(date -u +%T) resume kkl_H300_W2.5 to d/H = 4 on 1 thread (limit ${l}s)"
dynfrac run --resume "$ROOT/kkl_H300_W2.5" --set run.threads=1 --set run.wall_clock_limit=$l >> "$ROOT/kkl_H300_W2.5.log" 2>&1
rc=$?; echo "$(date -u +%T) end kkl_H300_W2.5 rc=$rc"
