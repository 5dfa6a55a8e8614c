#!/usr/bin/env bash
# Third part of the session-4 queue (after the column fix for resumed runs): waits for PID $3.
set -u
DEADLINE=$1; ROOT=$2; WAITPID=$3
while kill -0 "$WAITPID" 2>/dev/null; do sleep 10; done
CFG=validation/reproductions/long/ell0-oscillation-W1.16.toml
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
kick ell0_H200_gd1e-2_W1.16_kick ell0_W1.16_gd1e-2 --amplitude 0.05 --extra-distance 2.0
run kkl_H60_W120      $KKL --set grid.height=60  --set grid.width=120 --set run.max_distance=4 --set output.fields_every=20
run ell0_H150_gd1e-2  $CFG --set grid.height=150 --set grid.width=150 --set model.g_delta=0.01 --set output.fields_every=60
run kkl_H100_W200     $KKL --set grid.height=100 --set grid.width=200 --set run.max_distance=4 --set output.fields_every=40
kick ell0_H200_gd1e-2_W1.18_kick ell0_W1.18_gd1e-2 --amplitude 0.05 --extra-distance 1.5
