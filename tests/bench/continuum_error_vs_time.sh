#!/usr/bin/env bash
# Continuum model error against run time (benchmark, prints figures, asserts nothing):
#   bash tests/bench/continuum_error_vs_time.sh [OUT_DIR]   (default ./bench-out)
# Writes OUT_DIR/error_vs_time.{dat,gp,svg} with Debian's gnuplot.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-bench-out}
bash deploy/setup.sh >/dev/null
mkdir -p "$out"
build/continuum_bench --plot "$out"
(cd "$out" && gnuplot error_vs_time.gp) && echo "plot: $out/error_vs_time.svg"
