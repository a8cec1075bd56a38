#!/usr/bin/env bash
# Multiple time stepping against a smaller dt for the whole cell, for a small-intruder case (a
# benchmark, not a test: it prints figures and asserts nothing).
#
#   bash tests/bench/dem_mts.sh [PRESET] [STEPS]      (default S1 3000; paper scale, 1 thread)
#
# The stability check refuses the paper's S1..S4 at dt = 1e-6 s because of the intruder's
# contacts alone. Two ways to run them: the whole cell at the dt the check recommends
# (dt_s: auto), or the bulk at 1e-6 s with the intruder and its contacts on sub-steps
# (intruder_substeps: auto). The same soft preparation, each relaxed on its own scheme
# (dem_bench --relax-s), same machine, one invocation; the figure that compares them is
# simulated seconds per wall-clock second.
set -euo pipefail
cd "$(dirname "$0")/../.."
preset=${1:-S1}
steps=${2:-3000}
echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; $(date -u +%F)"
single=$(build/dem_bench --preset "$preset" --scale paper --threads 1 --steps "$steps")
multi=$(build/dem_bench --preset "$preset" --scale paper --threads 1 --steps "$steps" --substeps auto)
echo "== whole cell at the recommended dt (dt_s: auto)"
echo "$single"
echo "== bulk at the preset's dt, intruder sub-stepped (intruder_substeps: auto)"
echo "$multi"
a=$(echo "$single" | awk '$1 == 1 {print $5}')
b=$(echo "$multi" | awk '$1 == 1 {print $5}')
awk -v a="$a" -v b="$b" 'BEGIN { printf "\nsimulated time per wall second: sub-stepped / whole-cell dt = %.2f\n", b / a }'
