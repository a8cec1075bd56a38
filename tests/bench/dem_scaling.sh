#!/usr/bin/env bash
# Cost per particle-step against cell size (benchmark, prints figures, asserts nothing), one
# thread: the paper L2 physics (springs, dt) in a cell the quick scale's 12 mm long, the paper's
# L2 cell, and the paper's cell tiled 2, 4 and 8 times along the periodic axes; the quick L2
# cell (other physics: springs 100 times softer and dt 11 times longer, so more contacts a
# particle and a rebuild every ~25 steps, each printed); then L1 against L5 (one 6 mm intruder)
# on the paper's cell. Each line also gives the contacts a particle at the timed steps' start,
# the timed steps per neighbour-list rebuild, and the peak resident memory per particle.
# REFERENCE=1 also times LIGGGHTS and LAMMPS (one core each) on each cell's state after the
# warm-up, the same steps (as tests/bench/dem_vs_reference.sh does for one cell), and prints
# their ns/particle-step: how flat a mature code's curve is on the same machine.
#   bash tests/bench/dem_scaling.sh [STEPS]   (default 2000 timed steps)
#   REFERENCE=1 bash tests/bench/dem_scaling.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${1:-2000}
b=build/dem_bench
reference=${REFERENCE:-0}
export OMP_WAIT_POLICY=PASSIVE
if [ "$reference" = 1 ]; then
  SEGSCALE_REFERENCE=1 bash deploy/setup.sh >/dev/null
  source tests/bench/bench_lib.sh
fi
cache=$(mktemp -d)  # prepared cells, one per preset and scale (the tiles reuse the paper L2's)
trap 'rm -rf "$cache"' EXIT
echo "# $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), $(date -u +%F)"
last=%s  # the memory column, padded only when the references' columns follow it
[ "$reference" = 1 ] && last=%-14s
printf "%-24s %-10s %-16s %-16s %-18s %-14s $last" case particles particle_steps/s \
  ns/particle-step contacts/particle steps/rebuild bytes/particle
[ "$reference" = 1 ] && printf ' %-14s %s' LIGGGHTS_ns LAMMPS_ns
echo
ns() { awk -v r="$1" 'BEGIN {printf "%.1f", 1e9 / r}'; }  # from particle-steps/s
run() {  # label, dem_bench arguments (--preset P --scale S first; a --length-m after them)
  local label=$1; shift
  local snap; snap="$cache/$2_$4${6:+_$6}.snap"
  local ref=() refdir="$cache/reference"
  [ "$reference" = 1 ] && rm -rf "$refdir" && mkdir "$refdir" && ref=(--reference-dir "$refdir")
  local out; out=$("$b" --threads 1 --steps "$steps" --warmup 500 --prepared "$snap" "${ref[@]}" "$@")
  local n ps mem c rb
  n=$(sed -n 's/^# [^:]*: \([0-9]*\) particles.*/\1/p' <<<"$out")
  ps=$(awk '$1 == 1 {print $3}' <<<"$out")
  rb=$(awk -v s="$steps" '$1 == 1 {printf "%.0f", s / ($4 > 0 ? $4 : 1)}' <<<"$out")
  c=$(sed -n 's/^# the timed steps began with \([0-9.]*\) contacts.*/\1/p' <<<"$out")
  mem=$(sed -n 's/.*KiB: \([0-9]*\) bytes per particle (process).*/\1/p' <<<"$out")
  printf "%-24s %-10s %-16s %-16s %-18s %-14s $last" "$label" "$n" "$ps" "$(ns "$ps")" "$c" "$rb" \
    "$mem"
  if [ "$reference" = 1 ]; then
    run_references "$refdir"
    printf ' %-14s %s' "$(ns "$(reference_rate "$refdir/liggghts.out")")" \
      "$(ns "$(reference_rate "$refdir/lammps.out")")"
  fi
  echo
}
run "L2 paper, 12 mm long" --preset L2 --scale paper --length-m 0.012
run "L2 paper" --preset L2 --scale paper
run "L2 paper x2 (2x1)" --preset L2 --scale paper --tile 2,1
run "L2 paper x4 (2x2)" --preset L2 --scale paper --tile 2,2
run "L2 paper x8 (4x2)" --preset L2 --scale paper --tile 4,2
run "L2 quick" --preset L2 --scale quick
run "L1 paper" --preset L1 --scale paper
run "L5 paper" --preset L5 --scale paper
