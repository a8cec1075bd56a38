#!/usr/bin/env bash
# Continuum model error against run time (benchmark, prints figures, asserts nothing):
#   bash tests/bench/continuum_error_vs_time.sh [OUT_DIR]   (default ./bench-out)
# segscale (CVODE BDF, banded Jacobian) and, when Debian's python3-scipy is installed
# (SEGSCALE_REFERENCE=1 bash deploy/setup.sh), the same semi-discretisation with SciPy's
# solve_ivp BDF in the same invocation; then the fastest run of each at or below a relative COM
# error of 1e-6. Writes OUT_DIR/error_vs_time.{dat,gp,svg} with Debian's gnuplot.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-bench-out}
bash deploy/setup.sh >/dev/null
mkdir -p "$out"
build/continuum_bench --plot "$out" | tee "$out/segscale.txt"
ref=$(sed -n 's/.*COM_small = \([0-9.eE+-]*\) m.*/\1/p' "$out/segscale.txt")
fastest() {  # the fastest configuration with rel_com_error <= 1e-6
  awk '!/^#/ && $4 + 0 > 0 && $4 + 0 <= 1e-6 && (best == "" || $3 + 0 < best + 0) {best = $3; line = $0}
       END {print (best == "" ? "none reached 1e-6" : line)}' "$1"
}
echo "segscale fastest at <= 1e-6: $(fastest "$out/segscale.txt")"
if /usr/bin/python3 -c 'import scipy' 2>/dev/null; then
  echo "== SciPy solve_ivp BDF, the same semi-discretisation =="
  /usr/bin/python3 tests/bench/continuum_scipy.py "$ref" | tee "$out/scipy.txt"
  echo "scipy fastest at <= 1e-6:    $(fastest "$out/scipy.txt")"
else
  echo "(SciPy not installed: SEGSCALE_REFERENCE=1 bash deploy/setup.sh adds python3-scipy)"
fi
(cd "$out" && gnuplot error_vs_time.gp) && echo "plot: $out/error_vs_time.svg"
