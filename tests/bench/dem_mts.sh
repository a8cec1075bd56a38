#!/usr/bin/env bash
# Multiple time stepping against a smaller dt for the whole cell, for a small-intruder case (a
# benchmark, not a test: it prints figures and asserts nothing).
#
#   bash tests/bench/dem_mts.sh [PRESET] [STEPS]      (default S1 3000; paper scale, 1 thread)
#
# The stability check refuses the paper's S1..S4 at dt = 1e-6 s because of the intruder's
# contacts alone. Two ways to run them: the whole cell at the dt the check recommends
# (dt_s: auto), or the bulk at 1e-6 s with the intruder and its contacts on sub-steps
# (intruder_substeps: auto). Same machine, one invocation; the figure that compares them is
# simulated seconds per wall-clock second.
# Both time the same relaxed bed (one kept cell, relaxed at the recommended dt, which the
# sub-stepped runs read): relaxed each on its own scheme, as before, the two beds began their timed steps
# with 2.35 and 2.69 contacts a particle (S1, the bed's contact number breathes), which alone
# moved the ratio by about a tenth. ROUNDS rounds (default 3) in turn; the medians' ratio.
#   ROUNDS=5 bash tests/bench/dem_mts.sh S2
set -euo pipefail
cd "$(dirname "$0")/../.."
source tests/bench/bench_lib.sh
preset=${1:-S1}
steps=${2:-3000}
rounds=${ROUNDS:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; $(date -u +%F)"
args=(--preset "$preset" --scale paper --threads 1 --steps "$steps" --prepared "$work/cell.snap")
: > "$work/rates.txt"
for r in $(seq "$rounds"); do
  single=$(build/dem_bench "${args[@]}")
  multi=$(build/dem_bench "${args[@]}" --substeps auto)
  if [ "$r" = 1 ]; then
    echo "== whole cell at the recommended dt (dt_s: auto)"
    echo "$single"
    echo "== bulk at the preset's dt, intruder sub-stepped (intruder_substeps: auto)"
    echo "$multi"
  fi
  echo "$(echo "$single" | awk '$1 == 1 {print $5}') $(echo "$multi" | awk '$1 == 1 {print $5}')" >> "$work/rates.txt"
done
echo
echo "round  whole-cell dt (simulated s / wall s)  sub-stepped"
awk '{printf "%-6d %-38s %s\n", NR, $1, $2}' "$work/rates.txt"
awk "$bench_awk"'{ a[NR] = $1; b[NR] = $2 }
  END { ma = median(a, NR); mb = median(b, NR)
        printf "\nsimulated time per wall second: sub-stepped / whole-cell dt = %.2f (medians of %d rounds)\n", mb / ma, NR }' "$work/rates.txt"
