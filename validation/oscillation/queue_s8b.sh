#!/usr/bin/env bash
# Session 8: the element-consistent mass (model.mass = "element") at g_delta = 1e-4, ten times below the nodal
# mass's floor -- towards the paper's f = g -- on the loads that tip-split with the nodal mass at g_delta = 1e-2
# and 1e-3 (issue 12 item 4, the last suspect): ell = 0 H = 60xi at 1.6, ell = 0 H = 100xi at 1.4, KKL H = 100xi
# (W = 200xi) at 2.5. One core each, beside the H = 300xi run (queue_s8.sh).
#   Usage: queue_s8b.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
CFG=validation/reproductions/long/ell0-oscillation-W1.16.toml
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
EL="--set model.mass=element --set model.g_delta=1e-4 --set run.max_distance=4 --set run.stop_after_split=30"
run ell0_H60_W1.6_el1e-4 $CFG --set grid.height=60 --set grid.width=60 --set loading.w_over_gamma0=1.6 $EL --set output.fields_every=20
run ell0_H100_W1.4_el1e-4 $CFG --set grid.height=100 --set grid.width=100 --set loading.w_over_gamma0=1.4 $EL --set output.fields_every=40
run kkl_H100_W2.5_el1e-4 $KKL --set grid.height=100 --set grid.width=200 --set loading.w_over_gamma0=2.5 $EL --set output.fields_every=40
