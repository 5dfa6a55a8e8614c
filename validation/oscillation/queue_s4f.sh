#!/usr/bin/env bash
# Session-4 queue, last part: the KKL oscillation's amplitude against the load at H = 60xi and one box
# between the oscillating H = 60xi and the splitting H = 100xi. Two lanes, one core each.
set -u
ROOT=$1
KKL=validation/reproductions/long/kkl-fig1-W2.5.toml
run() { local name=$1; shift
  dynfrac run $KKL --out "$ROOT/$name" --set run.threads=1 --set run.wall_clock_limit=1200 \
      --set output.timeseries_every=25 --set run.max_distance=4 "$@" > "$ROOT/$name.log" 2>&1; }
( run kkl_H60_W2.2  --set grid.height=60 --set grid.width=120 --set output.fields_every=20 --set loading.w_over_gamma0=2.2
  run kkl_H60_W2.35 --set grid.height=60 --set grid.width=120 --set output.fields_every=20 --set loading.w_over_gamma0=2.35
  run kkl_H60_W2.65 --set grid.height=60 --set grid.width=120 --set output.fields_every=20 --set loading.w_over_gamma0=2.65 ) &
( run kkl_H80_W2.5  --set grid.height=80 --set grid.width=160 --set output.fields_every=30
  run kkl_H60_W2.8  --set grid.height=60 --set grid.width=120 --set output.fields_every=20 --set loading.w_over_gamma0=2.8 ) &
wait
