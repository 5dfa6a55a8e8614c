#!/usr/bin/env bash
# Session 10, one core, after the H = 200xi slow run: paper Fig. 5d's l > 0 part -- the modified degradation
# (g = phi^4, w = 1 - phi) with the neo-Hookean energy (l > 0), H = 60xi, W = 120xi, g_delta = 1e-2: the load
# sequence and the amplitude A(W/Gamma0) near onset, beside the KKL set's (straight 2.2, oscillating 2.35-2.5,
# tip-split 2.65 at this size). To d/H = 4 or 30xi past a split.
#   Usage: queue_s10b.sh DEADLINE_EPOCH ROOT [PID to wait for]
set -u
DEADLINE=$1; ROOT=$2
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
. validation/oscillation/queue_lib.sh
if [ -n "${3:-}" ]; then while kill -0 "$3" 2>/dev/null; do sleep 15; done; fi
for W in 2.4 2.2 2.6 2.8; do
  run nhmod_H60_W$W $KKL --set model.degradation=modified --set grid.height=60 --set grid.width=120 \
      --set loading.w_over_gamma0=$W --set run.max_distance=4 --set run.stop_after_split=30 --set output.fields_every=20
done
