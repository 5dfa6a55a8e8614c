#!/bin/bash
# Runs the reproduction sweeps one after the other (each on both cores); resumable: rerun to continue.
cd "$(dirname "$0")/../.." || exit 1
for name in "$@"; do
  dynfrac sweep "validation/reproductions/$name.toml" --workers 2 --out "validation/studies/$name"
  echo "sweep $name: exit $?"
done
