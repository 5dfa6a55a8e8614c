#!/usr/bin/env bash
# Session-5 queue: is there an oscillating window at H = 100xi for KKL (2.5 split there), and the
# l = 0 size scan's H = 150xi point. Two lanes, one core each; ends by DEADLINE (epoch s).
set -u
DEADLINE=$1; ROOT=$2
CFG=validation/reproductions/long/ell0-oscillation-W1.16.toml
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
( run kkl_H100_W2.35 $KKL --set grid.height=100 --set grid.width=200 --set run.max_distance=4 --set output.fields_every=40 --set loading.w_over_gamma0=2.35
  run kkl_H100_W2.2  $KKL --set grid.height=100 --set grid.width=200 --set run.max_distance=4 --set output.fields_every=40 --set loading.w_over_gamma0=2.2 ) &
( run ell0_H150_gd1e-2 $CFG --set grid.height=150 --set grid.width=150 --set model.g_delta=0.01 --set run.max_distance=4 --set output.fields_every=60 ) &
wait
