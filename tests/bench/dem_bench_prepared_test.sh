#!/usr/bin/env bash
# dem_bench's own tools, which the performance figures rest on: --prepared FILE writes the
# prepared cell on the first run and reads it on the next, and both runs end in the same state
# (the state_hash column) for each thread count. Two runs in two processes, so this also checks
# that a thread count gives the same bits from run to run (the threads take ranges from each
# other as each gets ahead; the result must not depend on who ran which), and that one and two
# threads give the same bits (no result depends on the thread count: System::bounds_).
# The relaxation on the preset's own springs is part of the kept cell (its tag names it, so a
# run asking for another does not read it), and every run says how many contacts a particle its timed steps began
# with (a settled bed under its lid has more than one; a popped one, far fewer).
# --length-m (the cost curve's small cell) makes a shorter cell, kept under its own tag, and
# refuses a length the scene's validation refuses (exit 2, naming the field). Bad arguments stop
# the run with exit 2 and the option named (a flag without its value, a typo, a value that is
# not a number): before, a lone trailing flag such as --help was skipped and the defaults timed.
#   dem_bench_prepared_test.sh DEM_BENCH
set -euo pipefail
bench=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
args=(--scale quick --threads 1,2 --steps 60 --warmup 20 --relax-s 0.002 --prepared "$work/cell.snap")
"$bench" "${args[@]}" > "$work/first.txt"
test -s "$work/cell.snap" || { echo "FAIL: --prepared wrote no file"; exit 1; }
grep -q "prepared cell read" "$work/first.txt" && { echo "FAIL: first run claims a cache"; exit 1; }
"$bench" "${args[@]}" > "$work/second.txt"
grep -q "prepared cell read from $work/cell.snap" "$work/second.txt" ||
  { echo "FAIL: second run did not read the prepared cell"; cat "$work/second.txt"; exit 1; }
hashes() { awk '$1 ~ /^[0-9]+$/ && NF == 6 { print $1, $6 }' "$1"; }
a=$(hashes "$work/first.txt") b=$(hashes "$work/second.txt")
[ "$(echo "$a" | wc -l)" = 2 ] || { echo "FAIL: expected two thread counts, got: $a"; exit 1; }
echo "$a" | grep -qvE '^[12] [0-9a-f]{16}$' && { echo "FAIL: malformed hash line: $a"; exit 1; }
[ "$a" = "$b" ] || { printf 'FAIL: state differs between runs\n%s\n--\n%s\n' "$a" "$b"; exit 1; }
[ "$(echo "$a" | awk '{ print $2 }' | sort -u | wc -l)" = 1 ] ||
  { printf 'FAIL: 1 and 2 threads end in different states\n%s\n' "$a"; exit 1; }
contacts=$(sed -n 's/^# the timed steps began with \([0-9.]*\) contacts a particle$/\1/p' "$work/second.txt")
awk -v c="$contacts" 'BEGIN { exit !(c > 1) }' ||
  { echo "FAIL: contacts a particle at the start '$contacts' (expected more than 1)"; exit 1; }
# The kept cell names its relaxation (the tag a later run must match to read it).
grep -aq "relaxed 0.002 s" "$work/cell.snap" ||
  { echo "FAIL: the kept cell does not name its relaxation"; exit 1; }
particles() { sed -n 's/^# [^:]*: \([0-9]*\) particles.*/\1/p' "$1"; }
"$bench" "${args[@]}" --threads 1 --length-m 0.008 > "$work/short.txt"
n_full=$(particles "$work/second.txt") n_short=$(particles "$work/short.txt")
awk -v a="$n_short" -v b="$n_full" 'BEGIN { exit !(a > 0.5 * b && a < 0.8 * b) }' ||
  { echo "FAIL: an 8 mm cell has $n_short particles against $n_full in 12 mm (expected 2/3)"; exit 1; }
grep -aq "0.008 m long" "$work/cell.snap" ||
  { echo "FAIL: the kept short cell does not name its length"; exit 1; }
set +e
"$bench" --length-m -0.01 --steps 1 2> "$work/bad.txt"
rc=$?
set -e
[ "$rc" = 2 ] && grep -q "length_m" "$work/bad.txt" ||
  { echo "FAIL: --length-m -0.01 gave exit $rc: $(cat "$work/bad.txt")"; exit 1; }
"$bench" --help > "$work/help.txt" && grep -q "^usage: dem_bench" "$work/help.txt" ||
  { echo "FAIL: --help did not print the usage"; exit 1; }
refuses() {  # expected text on stderr, then the arguments
  local want=$1 rc; shift
  set +e
  "$bench" "$@" > "$work/out.txt" 2> "$work/err.txt"
  rc=$?
  set -e
  [ "$rc" = 2 ] && grep -q -- "$want" "$work/err.txt" && ! grep -q "^threads " "$work/out.txt" ||
    { echo "FAIL: '$*' gave exit $rc: $(cat "$work/err.txt")"; exit 1; }
}
refuses "--steps needs a value" --steps
refuses "--steps abc" --steps abc
refuses "unknown option --thread" --thread 2
refuses "--threads 1,x" --threads 1,x
refuses "--tile 0,2" --tile 0,2
refuses "--tile 2,2x" --tile 2,2x
refuses "--tile 2" --tile 2
echo "ok: $a, $contacts contacts a particle, $n_short particles in 8 mm" | tr '\n' ' '
echo
