#!/usr/bin/env bash
# Two threads against one on a shared VM (a benchmark: it prints figures and asserts nothing).
#
#   bash tests/bench/dem_threads.sh [PRESET] [SCALE] [STEPS] [ROUNDS]   (default L2 paper 3000 10)
#   TILE=2,2 bash tests/bench/dem_threads.sh ...   (the prepared cell tiled NX by NY: dem_bench --tile)
#
# The two vCPUs of a shared VM need not run alike (here one often ran a quarter slower than the
# other, and which one changed over time), so "one thread" depends on the core it landed on.
# Each round therefore times, on the same prepared cell: one thread pinned to CPU 0, one pinned
# to CPU 1, two threads, and two pinned one-thread runs side by side (what the two cores give
# at most). It prints two threads against the faster core alone (the strict reading), against
# the mean of the two cores, and against the side-by-side pair, with the share of the loops'
# time the threads spent waiting (Team::stats), per round and as medians, and the state hashes
# every run ended with (one: no result depends on the thread count). Last, the ceiling the host
# itself allows two threads on the same day (build/team_bench: jobs of pure arithmetic as long
# as the two-thread step just measured, joined after every job as the step is, and unjoined),
# and the share of the joined ceiling the DEM's two threads reached, with how long a cache line
# takes from one vCPU to the other that day (the host may place the two on one die, about 50
# ns apart, or on two, about 180 ns: the two-thread ratio moved from 1.70x to 1.88x with it on
# one AMD EPYC VM, README "Performance").
set -euo pipefail
cd "$(dirname "$0")/../.."
source tests/bench/bench_lib.sh
preset=${1:-L2}
scale=${2:-paper}
steps=${3:-3000}
rounds=${4:-10}
bench=${DEM_BENCH:-build/dem_bench}
team_bench=${TEAM_BENCH:-build/team_bench}
[ "$(nproc)" -ge 2 ] || { echo "dem_threads.sh: needs 2 CPUs, this machine has $(nproc)" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
args=(--preset "$preset" --scale "$scale" --steps "$steps" --warmup 1000 --prepared "$work/p.snap"
  ${TILE:+--tile "$TILE"})
"$bench" "${args[@]}" --threads 1 > /dev/null  # prepares the cell once
rate() { awk -v t="$1" '$1 == t {print $3}' "$2"; }
echo "# $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) CPUs, $(date -u +%F); $preset/$scale${TILE:+ tiled $TILE}, $steps steps"
printf '%-6s %-11s %-11s %-11s %-11s %-11s %-7s %-9s %-9s %s\n' round cpu0 cpu1 "2 threads" \
  "side cpu0" "side cpu1" "idle %" "2T/fast" "2T/mean" "2T/side"
for r in $(seq "$rounds"); do
  taskset -c 0 "$bench" "${args[@]}" --threads 1 > "$work/a.txt"
  taskset -c 1 "$bench" "${args[@]}" --threads 1 > "$work/b.txt"
  "$bench" "${args[@]}" --threads 2 > "$work/t.txt"
  taskset -c 0 "$bench" "${args[@]}" --threads 1 > "$work/s0.txt" &
  taskset -c 1 "$bench" "${args[@]}" --threads 1 > "$work/s1.txt"
  wait
  for f in a b t s0 s1; do awk '$1 ~ /^[0-9]+$/ && NF == 6 { print $6 }' "$work/$f.txt"; done \
    >> "$work/hashes.txt"
  idle=$(sed -n 's/.*threads idle \([0-9.]*\) %.*/\1/p' "$work/t.txt")
  printf '%s %s %s %s %s %s %s\n' "$r" "$(rate 1 "$work/a.txt")" "$(rate 1 "$work/b.txt")" \
    "$(rate 2 "$work/t.txt")" "$(rate 1 "$work/s0.txt")" "$(rate 1 "$work/s1.txt")" "${idle:-nan}"
done | awk '{
  fast = $2 > $3 ? $2 : $3
  printf "%-6s %-11s %-11s %-11s %-11s %-11s %-7s %-9.3f %-9.3f %.3f\n", $1, $2, $3, $4, $5, $6, $7,
    $4 / fast, 2 * $4 / ($2 + $3), $4 / ($5 + $6)
}' | tee "$work/rounds.txt"
awk "$bench_awk"'{ for (c = 2; c <= 10; ++c) v[c, NR] = $c }
  END {
    n = NR
    printf "%-6s", "median"
    for (c = 2; c <= 10; ++c) {
      for (i = 1; i <= n; ++i) a[i] = v[c, i]
      m = median(a, n)
      if (c < 7) printf " %-11.4g", m  # the rates
      else if (c == 7) printf " %-7.2g", m  # idle %
      else printf " %-9.3f", m  # the ratios
    }
    printf "\n"
  }' "$work/rounds.txt" | tee "$work/median.txt"
# Results do not depend on the thread count (System::bounds_): every run ends in one state.
echo "# state hashes over all runs, 1 and 2 threads: $(sort -u "$work/hashes.txt" | tr '\n' ' ')" \
  "($(sort -u "$work/hashes.txt" | wc -l) distinct; 1 expected)"
# The host's ceiling: fixed jobs as long as a median two-thread step of the runs above.
particles=$(sed -n 's/^# [^:]*: \([0-9]*\) particles.*/\1/p' "$work/t.txt" | head -1)
# From the median row above: two threads against the faster core, and the two-thread rate.
ratio=$(awk '{ print $8 }' "$work/median.txt")
step_us=$(awk -v n="$particles" '{ printf "%.0f", 1e6 * n / $4 }' "$work/median.txt")
# 100,000 empty jobs first: 500,000 hand-offs of one line for its latency (about a second).
"$team_bench" --jobs 100000 --work-us "$step_us" --chunks 4000 --rounds 3 |
  sed -n '/^cache line/p; /^fixed jobs/,$p' | tee "$work/team.txt"
sed -n 's/^median: two threads joined after every job \([0-9.]*\)x.*/\1/p' "$work/team.txt" |
  awk -v r="$ratio" '{ printf "# two threads reached %.3f of the host'"'"'s joined ceiling (%.3fx / %.3fx)\n", r / $1, r, $1 }'
