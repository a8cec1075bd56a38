#!/usr/bin/env bash
# DEM throughput of segscale against LIGGGHTS and LAMMPS on the same state, same machine, same
# invocation (a benchmark, not a test: it prints figures and asserts nothing).
#
#   bash tests/bench/dem_vs_reference.sh [PRESET] [SCALE] [STEPS]     (default L2 paper 3000)
#   REPEATS=5 bash tests/bench/dem_vs_reference.sh   (rounds, default 3)
#   SKIN=0.00012 bash tests/bench/dem_vs_reference.sh  (another Verlet skin, m, for all three)
#   DEM_BENCH=build-native/dem_bench bash tests/bench/dem_vs_reference.sh   (another build, e.g.
#   SEGSCALE_BUILD_DIR=build-native SEGSCALE_NATIVE=ON bash deploy/setup.sh)
#
# segscale prepares the cell (springs at most as stiff as the quick scale, preparation only),
# shears it with the preset's own law and dt for 0.06 s (dem_bench --relax-s: the soft-settled
# bed pops on the stiff springs and needs that long to shear densely again) and 1000 warm-up
# steps, times STEPS steps at 1 and 2 threads, and
# writes that state for LIGGGHTS (pair gran model hooke/stiffness tangential history,
# limitForce on) and LAMMPS (pair gran/hooke/history), which then run the same STEPS steps on
# one core. Differences in the references' scene, stated so the ratio is read fairly: their lid
# moves at u0 with a fixed height (segscale's lid also balances p0*A, a negligible cost), and
# they have no backing planes behind the wall layers. Same particles, skin, dt and law.
# The three codes run in turn, REPEATS rounds (segscale from the same prepared cell each
# round), so that the machine's slow spells fall on all of them: each code's median and best
# rate, and the ratios of the medians and of the bests, which read the same on a quiet machine.
# Last, two 1-thread segscale runs side by side: what the two cores give at most, against which
# the two-thread figure reads fairly.
set -euo pipefail
cd "$(dirname "$0")/../.."
preset=${1:-L2}
scale=${2:-paper}
steps=${3:-3000}
repeats=${REPEATS:-3}
SEGSCALE_REFERENCE=1 bash deploy/setup.sh >/dev/null
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

source tests/bench/bench_lib.sh
echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; $(date -u +%F)"
: > "$work/rates.txt"
for r in $(seq "$repeats"); do
  ref=()
  [ "$r" = 1 ] && ref=(--reference-dir "$work")
  [ -n "${SKIN:-}" ] && ref+=(--skin "$SKIN")
  "${DEM_BENCH:-build/dem_bench}" --preset "$preset" --scale "$scale" --threads 1,2 --steps "$steps" \
    --warmup 1000 --prepared "$work/prepared.snap" "${ref[@]}" > "$work/segscale.txt"
  [ "$r" = 1 ] && cat "$work/segscale.txt"
  run_references "$work"
  printf '%s %s %s %s\n' "$(awk '$1 == 1 {print $3}' "$work/segscale.txt")" \
    "$(awk '$1 == 2 {print $3}' "$work/segscale.txt")" "$(reference_rate "$work/liggghts.out")" \
    "$(reference_rate "$work/lammps.out")" >> "$work/rates.txt"
done
printf '\n%-6s %-18s %-18s %-18s %s\n' round "segscale 1 thread" "segscale 2 threads" \
  "LIGGGHTS 3.8 (1)" "LAMMPS (1)"
awk '{printf "%-6d %-18s %-18s %-18s %s\n", NR, $1, $2, $3, $4}' "$work/rates.txt"
# Median and best per column, then the ratios.
awk "$bench_awk"'
  { for (c = 1; c <= 4; ++c) v[c, NR] = $c }
  END {
    n = NR
    for (c = 1; c <= 4; ++c) {
      for (i = 1; i <= n; ++i) a[i] = v[c, i]
      med[c] = median(a, n)
      best[c] = a[n]  # sorted by median()
    }
    printf "%-6s %-18.4g %-18.4g %-18.4g %.4g\n%-6s %-18.4g %-18.4g %-18.4g %.4g\n", "median", med[1], med[2], med[3], med[4], "best", best[1], best[2], best[3], best[4]
    printf "\nsegscale / LIGGGHTS = %.2f (medians), %.2f (bests); segscale / LAMMPS = %.2f, %.2f; 2 threads / 1 thread = %.2f, %.2f\n", med[1] / med[3], best[1] / best[3], med[1] / med[4], best[1] / best[4], med[2] / med[1], best[2] / best[1]
  }' "$work/rates.txt"
# What two threads are measured against: this machine's two cores each running one thread of
# its own (two 1-thread segscale runs at once, same prepared cell). On a shared VM the two
# vCPUs need not run alike, and then no division of the work reaches twice one thread.
bench=${DEM_BENCH:-build/dem_bench}
side=("$bench" --preset "$preset" --scale "$scale" --threads 1 --steps "$steps" --warmup 1000
  --prepared "$work/prepared.snap" ${SKIN:+--skin "$SKIN"})
"${side[@]}" > "$work/side1.txt" & "${side[@]}" > "$work/side2.txt"
wait
s1=$(awk '$1 == 1 {print $3}' "$work/side1.txt") s2=$(awk '$1 == 1 {print $3}' "$work/side2.txt")
awk -v a="$s1" -v b="$s2" "$bench_awk"'NR == FNR { r[NR] = $1; t[NR] = $2; n = NR; next } END {
  m1 = median(r, n); m2 = median(t, n)
  printf "two 1-thread runs side by side: %.4g and %.4g (sum %.2fx the 1-thread median); 2 threads reached %.2f of that sum (medians)\n", a, b, (a + b) / m1, m2 / (a + b)
}' "$work/rates.txt" /dev/null
