#!/usr/bin/env bash
# Session-6 queue, third part (in place of KKL H = 150xi at 1.95, stopped after 3.6 min): l = 0 at the paper's
# box, W/G0 = 1.32 — straight to d/H = 4 in session 5 with its envelope growing at the end — run on to d/H = 6:
# does the growth saturate (an oscillation) or end in a split?  Usage: queue_s6c.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
CFG=validation/reproductions/long/ell0-oscillation-W1.16.toml
. validation/oscillation/queue_lib.sh
run ell0_H200_W1.32_d6 $CFG --set grid.height=200 --set grid.width=200 --set model.g_delta=0.01 --set run.max_distance=6 --set run.stop_after_split=30 --set output.fields_every=40 --set loading.w_over_gamma0=1.32
