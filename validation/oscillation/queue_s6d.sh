#!/usr/bin/env bash
# Session-6 queue, last part: KKL H = 150xi at W/G0 = 2.4 (between 2.3, oscillating, and 2.5, tip-split), one run
# on both cores (run.threads = 2) with the session's last 30 minutes. Usage: queue_s6d.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
run kkl_H150_W2.4 $KKL --set grid.height=150 --set grid.width=300 --set run.max_distance=4 --set run.stop_after_split=30 --set output.fields_every=40 --set loading.w_over_gamma0=2.4 --set run.threads=2
