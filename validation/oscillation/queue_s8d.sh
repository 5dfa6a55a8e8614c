#!/usr/bin/env bash
# Session 8: the KKL strip with the element mass at g_delta = 1e-3, H = 60xi (W = 120xi), W/G0 = 2.5 (oscillating
# with the nodal mass at 1e-2 and 1e-3): at the auto dt (the element mass's: 6.8e-3) and at the nodal 1e-3 run's
# 2.16e-3, to see whether the H = 100xi runaway (a broken node at 164 c_s, t = 157) is the step's.
#   Usage: queue_s8d.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
EL="--set model.mass=element --set model.g_delta=1e-3 --set run.max_distance=4 --set run.stop_after_split=30 --set output.fields_every=20"
run kkl_H60_W2.5_el1e-3 $KKL --set grid.height=60 --set grid.width=120 --set loading.w_over_gamma0=2.5 $EL
run kkl_H60_W2.5_el1e-3_dt2.16e-3 $KKL --set grid.height=60 --set grid.width=120 --set loading.w_over_gamma0=2.5 $EL --set time.dt=0.00216 --set time.phi_substeps=1
