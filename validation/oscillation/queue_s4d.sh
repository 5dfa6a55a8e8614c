#!/usr/bin/env bash
# Session-4 queue, part 4: runs that isolate one suspect each (issue 12 item 4) at H = W = 60xi, then the
# KKL size scan and the H = 150xi l = 0 run. Waits for PID $3 first.
set -u
DEADLINE=$1; ROOT=$2; WAITPID=$3
while kill -0 "$WAITPID" 2>/dev/null; do sleep 10; done
CFG=validation/reproductions/long/ell0-oscillation-W1.16.toml
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
H60="--set grid.height=60 --set grid.width=60 --set model.g_delta=0.01 --set output.fields_every=20"
run ell0_H60_kick      $CFG $H60 --set setup.kick_time=250 --set setup.kick_amplitude=0.1
run ell0_H60_nowake    $CFG $H60 --set damping.behind_tip=0
run ell0_H60_noise1e-2 $CFG $H60 --set setup.noise=0.01
run ell0_H60_W1.4      $CFG $H60 --set loading.w_over_gamma0=1.4
run ell0_H60_W2.0      $CFG $H60 --set loading.w_over_gamma0=2.0
run ell0_H60_gd1e-4    $CFG --set grid.height=60 --set grid.width=60 --set model.g_delta=0.0001 --set output.fields_every=20
run kkl_H60_W120       $KKL --set grid.height=60  --set grid.width=120 --set run.max_distance=4 --set output.fields_every=20
run kkl_H100_W200      $KKL --set grid.height=100 --set grid.width=200 --set run.max_distance=4 --set output.fields_every=40
run ell0_H60_dt8e-4    $CFG $H60 --set time.dt=0.0008 --set time.phi_substeps=1
run ell0_H150_gd1e-2   $CFG --set grid.height=150 --set grid.width=150 --set model.g_delta=0.01 --set output.fields_every=60
