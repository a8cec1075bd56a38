# Shared by the benchmark scripts (source it from the repository root).
#
#   reference_rate LOGFILE: the particle-steps per second of a LIGGGHTS or LAMMPS run, from the
#   log line "Loop time of T on P procs for N steps with M atoms" that both print.
#   run_references DIR: runs the LIGGGHTS and LAMMPS inputs dem_bench --reference-dir wrote in
#   DIR (logs DIR/liggghts.out, DIR/lammps.out); on a failure prints the log's tail and exits 1.
#   $bench_awk: awk functions for the scripts' summaries, to put before an awk program
#   (awk "$bench_awk"'...'): sort_values(v, n) sorts v[1..n] in place, ascending; median(v, n)
#   sorts them and returns their median (the middle one, or the mean of the middle two).
reference_rate() {
  sed -n 's/^Loop time of \([0-9.e+-]*\) on .* for \([0-9]*\) steps with \([0-9]*\) atoms.*/\1 \2 \3/p' "$1" |
    awk '{printf "%.4g", $2 * $3 / $1}'
}
run_references() {
  (cd "$1" && liggghts -in in.liggghts -log none > liggghts.out 2>&1) ||
    { tail "$1/liggghts.out"; exit 1; }
  (cd "$1" && lmp -in in.lammps -log none > lammps.out 2>&1) || { tail "$1/lammps.out"; exit 1; }
}
# shellcheck disable=SC2034  # used by the scripts that source this file
bench_awk='
function sort_values(v, n,   i, j, t) {
  for (i = 1; i <= n; ++i) for (j = i + 1; j <= n; ++j) if (v[j] < v[i]) { t = v[i]; v[i] = v[j]; v[j] = t }
}
function median(v, n) {
  sort_values(v, n)
  return n % 2 ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2
}
'
