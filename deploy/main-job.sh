#!/usr/bin/env bash
# The main job: the paper's study at the quick scale, end to end on this machine. It starts a
# daemon on loopback (SQLite and HDF5 under ./segscale-data), submits the `quick` campaign
# (S1..S5 and L1..L5 with one replica each, M1..M3, the analysis, a continuum comparison per
# mixture), waits for it, prints the table beside the paper's values, writes the figures to
# ./segscale-report and stops the daemon. Run again, it finds the finished jobs (identical
# scenes are deduplicated) and only redraws the report.
#
# Environment (all optional): SEGSCALE_BIN (build/segscale), SEGSCALE_DATA (./segscale-data),
# SEGSCALE_REPORT (./segscale-report), SEGSCALE_PORT (18080), SEGSCALE_WORKERS (the cores),
# SEGSCALE_REPLICAS (1).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${SEGSCALE_BIN:-build/segscale}
data=${SEGSCALE_DATA:-./segscale-data}
report=${SEGSCALE_REPORT:-./segscale-report}
port=${SEGSCALE_PORT:-18080}
workers=${SEGSCALE_WORKERS:-$(nproc)}
url=http://127.0.0.1:$port
[ -x "$bin" ] || { echo "main-job: $bin not found; run 'bash deploy/setup.sh' first" >&2; exit 2; }
if curl -fsS "$url/v1/health" >/dev/null 2>&1; then
  echo "main-job: something already listens on port $port; set SEGSCALE_PORT" >&2
  exit 2
fi
mkdir -p "$data"
# One thread per job and one job per core: DEM jobs scale best that way, and idle threads
# must not spin on the cores the other jobs use (OMP_WAIT_POLICY, see engine/core/team.h).
export OMP_WAIT_POLICY=PASSIVE
"$bin" serve --listen "127.0.0.1:$port" --data "$data" --workers "$workers" --threads-per-job 1 \
  2>>"$data/serve.log" &
pid=$!
stop() { kill -TERM "$pid" 2>/dev/null && wait "$pid" 2>/dev/null || true; }
trap stop EXIT
for _ in $(seq 100); do curl -fsS "$url/v1/health" >/dev/null 2>&1 && break; sleep 0.1; done
curl -fsS "$url/v1/health" >/dev/null || { echo "main-job: the daemon did not start:" >&2; cat "$data/serve.log" >&2; exit 4; }
echo "main-job: daemon on $url (log: $data/serve.log), $workers workers" >&2
start=$(date +%s)
cid=$("$bin" campaign --server "$url" --preset paper --scale quick --replicas "${SEGSCALE_REPLICAS:-1}" |
  sed -n 's/^  "id": "\(c[0-9a-f]*\)".*/\1/p' | head -1)
[ -n "$cid" ] || { echo "main-job: the campaign was not accepted" >&2; exit 4; }
echo "main-job: campaign $cid submitted; progress below (Ctrl-C stops; a rerun resumes)" >&2
rc=0
"$bin" report "$cid" --server "$url" --out "$report" --wait || rc=$?
echo "main-job: $(( $(date +%s) - start )) s; figures in $report/" >&2
exit $rc
