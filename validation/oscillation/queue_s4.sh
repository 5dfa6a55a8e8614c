#!/usr/bin/env bash
# Session-4 queue for issue 12 (one core per run). Usage: queue_s4.sh DEADLINE_EPOCH_S OUTROOT
# Each run's wall-clock limit is cut so that the queue ends before DEADLINE.
set -u
DEADLINE=$1; ROOT=$2
CFG=validation/reproductions/long/ell0-oscillation-W1.16.toml
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
run ell0_H60_gd1e-2   $CFG --set grid.height=60  --set grid.width=60  --set model.g_delta=0.01 --set output.fields_every=20
run ell0_H100_gd1e-2  $CFG --set grid.height=100 --set grid.width=100 --set model.g_delta=0.01 --set output.fields_every=40
run ell0_H100_gd1e-3  $CFG --set grid.height=100 --set grid.width=100 --set model.g_delta=0.001 --set output.fields_every=40
run ell0_H150_gd1e-2  $CFG --set grid.height=150 --set grid.width=150 --set model.g_delta=0.01 --set output.fields_every=60
run kkl_H60_W120      $KKL --set grid.height=60  --set grid.width=120 --set run.max_distance=4 --set output.fields_every=20
run kkl_H100_W200     $KKL --set grid.height=100 --set grid.width=200 --set run.max_distance=4 --set output.fields_every=40
run ell0_H200_gd1e-2_noise1e-2 $CFG --set model.g_delta=0.01 --set setup.noise=0.01 --set output.fields_every=100
run kkl_H150_W300     $KKL --set grid.height=150 --set grid.width=300 --set run.max_distance=4 --set output.fields_every=60
