#!/usr/bin/env bash
# Session 9: stability of the neo-Hookean time step above the adopted 0.4 x the mechanical limit, on the
# strips that tip-split (the branches' compressed broken material is what blew up at 0.59 and 0.8), with the
# branches left to grow (no stop_after_split: to d/H = 4 or t = 600; the session-5 runs stopped 30xi past
# the fork, and the 0.59 blow-up came 33xi past it), then the
# accuracy runs of the candidate 0.44 x (3 phi sub-steps at g_delta = 1e-2) for validation/time_step.py.
#   Usage: queue_s9.sh DEADLINE_EPOCH ROOT TSROOT
set -u
DEADLINE=$1; ROOT=$2; TS=$3
HERE=$(cd "$(dirname "$0")" && pwd)
source "$HERE/../oscillation/queue_lib.sh"
K="$HERE/kkl_H60_W3.toml"
at() {  # at NAME CONFIG FRACTION [KEY=VALUE ...]: a run at FRACTION x the mechanical limit (its own phi sub-steps)
  local name=$1 cfg=$2 fr=$3; shift 3
  read dt k < <(python "$HERE/../time_step_fraction.py" "$cfg" "$fr" "$@")
  local sets=(); for o in "$@"; do sets+=(--set "$o"); done
  echo "$(date -u +%T) $name: dt = $dt, $k phi sub-steps ($fr x)"
  run "$name" "$cfg" "${sets[@]}" --set time.dt=$dt --set time.phi_substeps=$k --set run.stop_after_split=1000
}
at kkl_H60_W3_f0.44_long "$K" 0.44
at kkl_H60_W3_f0.50_long "$K" 0.50
at kkl_H60_W2.8_f0.50_long "$K" 0.50 loading.w_over_gamma0=2.8
at kkl_H60_W2.65_f0.50_long "$K" 0.50 loading.w_over_gamma0=2.65
at kkl_H60_W3_f0.40_long "$K" 0.40
at kkl_H60_W2.8_gd1e-3_f0.50_long "$K" 0.50 loading.w_over_gamma0=2.8 model.g_delta=1e-3
# accuracy runs at 0.44 x, compared with the session-5 baselines at dt = 8e-4 by validation/time_step.py
acc() {  # acc CASE CONFIG|- [KEY=VALUE ...]
  local name=$1 cfg=$2; shift 2
  read dt k < <(python "$HERE/../time_step_fraction.py" "$cfg" 0.44 "$@")
  local sets=(); for o in "$@"; do sets+=(--set "$o"); done
  local l=$(left); echo "$(date -u +%T) accuracy $name: dt = $dt, $k phi sub-steps"
  if [ "$cfg" = - ]; then cfg=(); else cfg=("$cfg"); fi
  dynfrac run "${cfg[@]}" --out "$TS/${name}_auto" --quiet --set run.threads=1 --set run.wall_clock_limit=$l \
      "${sets[@]}" --set time.dt=$dt --set time.phi_substeps=$k > "$TS/${name}_auto.log" 2>&1
  echo "$(date -u +%T) end $name rc=$?"
}
acc default -
acc kkl_H60_W3 "$K"
acc beta2.8 - model.beta=2.8
