# Shared by the session-4 queues (source it after setting DEADLINE, an epoch time, and ROOT, the run folder).
# run NAME CONFIG [--set …]: one run on one core, its wall-clock limit cut so the queue ends by DEADLINE.
# kick NAME SOURCE-RUN [kick_continue.py options]: continue a finished run with a lateral tip kick.
left() { echo $(( DEADLINE - $(date +%s) )); }
run() {
  local name=$1 cfg=$2 rc; shift 2; local l=$(left)
  if (( l < 240 )); then echo "skip $name (only ${l}s left)"; return; fi
  echo "$(date -u +%T) start $name (limit ${l}s)"
  dynfrac run "$cfg" --out "$ROOT/$name" --set run.threads=1 --set run.wall_clock_limit=$l \
      --set output.timeseries_every=25 "$@" > "$ROOT/$name.log" 2>&1
  rc=$?  # (before $(date): a command substitution resets $?)
  echo "$(date -u +%T) end $name rc=$rc"
}
kick() {
  local name=$1 src=$2; shift 2; local l=$(left)
  if (( l < 240 )); then echo "skip $name (only ${l}s left)"; return; fi
  echo "$(date -u +%T) start $name (limit ${l}s)"
  python validation/oscillation/kick_continue.py "$ROOT/$src" "$ROOT/$name" --wall $l "$@" > "$ROOT/$name.log" 2>&1
  echo "$(date -u +%T) end $name rc=$?"
}
