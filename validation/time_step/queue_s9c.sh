#!/usr/bin/env bash
# Session 9: the g_delta = 1e-3 strip that blew up at 0.5 x (KKL H = 60xi, W/Gamma0 = 2.8, branches left to grow),
# at 0.44 x and 0.40 x.   Usage: queue_s9c.sh DEADLINE_EPOCH ROOT
set -u
DEADLINE=$1; ROOT=$2
HERE=$(cd "$(dirname "$0")" && pwd)
source "$HERE/../oscillation/queue_lib.sh"
K="$HERE/kkl_H60_W3.toml"
at() {
  local name=$1 cfg=$2 fr=$3; shift 3
  read dt k < <(python "$HERE/../time_step_fraction.py" "$cfg" "$fr" "$@")
  local sets=(); for o in "$@"; do sets+=(--set "$o"); done
  echo "$(date -u +%T) $name: dt = $dt, $k phi sub-steps ($fr x)"
  run "$name" "$cfg" "${sets[@]}" --set time.dt=$dt --set time.phi_substeps=$k --set run.stop_after_split=1000
}
at kkl_H60_W2.8_gd1e-3_f0.44_long "$K" 0.44 loading.w_over_gamma0=2.8 model.g_delta=1e-3
at kkl_H60_W2.8_gd1e-3_f0.40_long "$K" 0.40 loading.w_over_gamma0=2.8 model.g_delta=1e-3
