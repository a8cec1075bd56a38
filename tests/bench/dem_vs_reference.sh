#!/usr/bin/env bash
# DEM throughput of segscale against LIGGGHTS and LAMMPS on the same state, same machine, same
# invocation (a benchmark, not a test: it prints figures and asserts nothing).
#
#   bash tests/bench/dem_vs_reference.sh [PRESET] [SCALE] [STEPS]     (default L2 paper 3000)
#   DEM_BENCH=build-native/dem_bench bash tests/bench/dem_vs_reference.sh   (another build, e.g.
#   SEGSCALE_BUILD_DIR=build-native SEGSCALE_NATIVE=ON bash deploy/setup.sh)
#
# segscale prepares the cell (springs at most as stiff as the quick scale, preparation only), shears it with the
# preset's own law and dt for 1000 warm-up steps, times STEPS steps at 1 and 2 threads, and
# writes that state for LIGGGHTS (pair gran model hooke/stiffness tangential history,
# limitForce on) and LAMMPS (pair gran/hooke/history), which then run the same STEPS steps on
# one core. Differences in the references' scene, stated so the ratio is read fairly: their lid
# moves at u0 with a fixed height (segscale's lid also balances p0*A, a negligible cost), and
# they have no backing planes behind the wall layers. Same particles, skin, dt and law.
set -euo pipefail
cd "$(dirname "$0")/../.."
preset=${1:-L2}
scale=${2:-paper}
steps=${3:-3000}
SEGSCALE_REFERENCE=1 bash deploy/setup.sh >/dev/null
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; $(date -u +%F)"
"${DEM_BENCH:-build/dem_bench}" --preset "$preset" --scale "$scale" --threads 1,2 --steps "$steps" \
  --warmup 1000 --reference-dir "$work" | tee "$work/segscale.txt"
ours=$(awk '$1 == 1 {print $3}' "$work/segscale.txt")
ours2=$(awk '$1 == 2 {print $3}' "$work/segscale.txt")

rate() {  # particle-steps/s from a LAMMPS-family "Loop time of T on P procs for N steps with M atoms"
  sed -n 's/^Loop time of \([0-9.e+-]*\) on .* for \([0-9]*\) steps with \([0-9]*\) atoms.*/\1 \2 \3/p' "$1" |
    awk '{printf "%.4g", $2 * $3 / $1}'
}
(cd "$work" && liggghts -in in.liggghts -log none > liggghts.out 2>&1) || { tail "$work/liggghts.out"; exit 1; }
(cd "$work" && lmp -in in.lammps -log none > lammps.out 2>&1) || { tail "$work/lammps.out"; exit 1; }
lig=$(rate "$work/liggghts.out")
lmp=$(rate "$work/lammps.out")
printf '\n%-28s %s\n' "code (1 core)" "particle-steps/s"
printf '%-28s %s\n' "segscale" "$ours" "LIGGGHTS 3.8 hooke/stiffness" "$lig" "LAMMPS gran/hooke/history" "$lmp"
awk -v a="$ours" -v b="$lig" -v c="$lmp" -v d="$ours2" 'BEGIN {
  printf "\nsegscale / LIGGGHTS = %.2f, segscale / LAMMPS = %.2f, segscale 2 threads / 1 thread = %.2f\n", a / b, a / c, d / a }'
