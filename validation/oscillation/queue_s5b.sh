#!/usr/bin/env bash
# Session-5 queue, second part (run as waiter scripts beside queue_s5.sh, one core each, with the package of
# the session's exact-booking commit frozen on PYTHONPATH while the tree was being refactored):
#   KKL H = 100xi at W/G0 = 2.2 and 2.05 (the lower edge of the window), l = 0 at the paper's box at 1.28, 1.36.
# Usage: validation/oscillation/queue_s5b.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
CFG=validation/reproductions/long/ell0-oscillation-W1.16.toml
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
( run kkl_H100_W2.2  $KKL --set grid.height=100 --set grid.width=200 --set run.max_distance=4 --set output.fields_every=40 --set loading.w_over_gamma0=2.2
  run ell0_H200_W1.36 $CFG --set grid.height=200 --set grid.width=200 --set model.g_delta=0.01 --set run.max_distance=4 --set run.stop_after_split=30 --set output.fields_every=40 --set loading.w_over_gamma0=1.36 ) &
( run ell0_H200_W1.28 $CFG --set grid.height=200 --set grid.width=200 --set model.g_delta=0.01 --set run.max_distance=4 --set run.stop_after_split=30 --set output.fields_every=40 --set loading.w_over_gamma0=1.28
  run kkl_H100_W2.05 $KKL --set grid.height=100 --set grid.width=200 --set run.max_distance=4 --set output.fields_every=40 --set loading.w_over_gamma0=2.05 ) &
wait
# then, after the split at 1.36, longer branches for the half-angle, and the load between 1.28 and 1.36:
#   python validation/oscillation/kick_continue.py ROOT/ell0_H200_W1.36 ROOT/ell0_H200_W1.36_long --no-kick \
#       --extra-distance 0.6 --set run.stop_after_split=80
#   run ell0_H200_W1.32 $CFG --set grid.height=200 --set grid.width=200 --set model.g_delta=0.01 --set run.max_distance=4 \
#       --set run.stop_after_split=30 --set output.fields_every=40 --set loading.w_over_gamma0=1.32
