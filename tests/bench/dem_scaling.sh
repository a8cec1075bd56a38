#!/usr/bin/env bash
# Cost per particle-step against cell size (benchmark, prints figures, asserts nothing): the
# quick L2 cell, the paper's L2 cell, and the paper's cell tiled 2, 4 and 8 times along the
# periodic axes, one thread; then L1 against L5 (one 6 mm intruder) on the paper's cell. Each
# line also gives the peak resident memory per particle.
#   bash tests/bench/dem_scaling.sh [STEPS]   (default 2000 timed steps)
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${1:-2000}
b=build/dem_bench
export OMP_WAIT_POLICY=PASSIVE
cache=$(mktemp -d)  # prepared cells, one per preset and scale (the tiles reuse the paper L2's)
trap 'rm -rf "$cache"' EXIT
echo "# $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), $(date -u +%F)"
printf '%-22s %-10s %-16s %-14s %s\n' case particles particle_steps/s ns/particle-step bytes/particle
run() {  # label, dem_bench arguments...
  local label=$1; shift
  local snap; snap="$cache/$2_$4.snap"  # arguments start with --preset P --scale S
  local out; out=$("$b" --threads 1 --steps "$steps" --warmup 500 --prepared "$snap" "$@")
  local n ps mem
  n=$(sed -n 's/^# [^:]*: \([0-9]*\) particles.*/\1/p' <<<"$out")
  ps=$(awk '$1 == 1 {print $3}' <<<"$out")
  mem=$(sed -n 's/.*KiB: \([0-9]*\) bytes per particle (process).*/\1/p' <<<"$out")
  printf '%-22s %-10s %-16s %-14s %s\n' "$label" "$n" "$ps" "$(awk -v r="$ps" 'BEGIN {printf "%.1f", 1e9 / r}')" "$mem"
}
run "L2 quick" --preset L2 --scale quick
run "L2 paper" --preset L2 --scale paper
run "L2 paper x2 (2x1)" --preset L2 --scale paper --tile 2,1
run "L2 paper x4 (2x2)" --preset L2 --scale paper --tile 2,2
run "L2 paper x8 (4x2)" --preset L2 --scale paper --tile 4,2
run "L1 paper" --preset L1 --scale paper
run "L5 paper" --preset L5 --scale paper
