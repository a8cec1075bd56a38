#!/usr/bin/env bash
# Daemon load (benchmark, prints figures, asserts nothing): status requests per second on
# loopback from wrk (Debian's wrk; SEGSCALE_REFERENCE=1 bash deploy/setup.sh installs it) while
# two dem jobs compute, and how much the load slows the jobs.
#   bash tests/bench/daemon_load.sh [SECONDS] [CONNECTIONS]   (default 10 s, 16 connections)
set -euo pipefail
cd "$(dirname "$0")/../.."
secs=${1:-10} conns=${2:-16}
command -v wrk >/dev/null || { echo "wrk is not installed (SEGSCALE_REFERENCE=1 bash deploy/setup.sh)"; exit 2; }
bin=build/segscale
work=$(mktemp -d)
port=$((20000 + RANDOM % 20000))
url=http://127.0.0.1:$port
export OMP_WAIT_POLICY=PASSIVE
"$bin" serve --listen 127.0.0.1:$port --data "$work/data" --workers 2 --threads-per-job 1 2>"$work/log" &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null; rm -rf "$work"' EXIT
for _ in $(seq 100); do curl -fsS "$url/v1/health" >/dev/null 2>&1 && break; sleep 0.1; done
ids=()
for seed in 1 2; do
  ids+=("$(curl -fsS -X POST -d "{\"kind\":\"dem\",\"preset\":\"L2\",\"scale\":\"quick\",\"seed\":$seed,\"overrides\":{\"duration_s\":100}}" \
    "$url/v1/jobs" | sed -n 's/.*"id": *"\([^"]*\)".*/\1/p')")
done
fraction() {  # retried: under the load a single request may time out
  local f=
  for _ in $(seq 20); do
    f=$(curl -fsS -m 5 "$url/v1/jobs/$1" 2>/dev/null | sed -n 's/.*"fraction": *\([0-9.eE+-]*\).*/\1/p')
    [ -n "$f" ] && break
  done
  echo "$f"
}
state() { curl -fsS "$url/v1/jobs/$1" | sed -n 's/.*"state": *"\([a-z]*\)".*/\1/p'; }
# Wait until both are in their sheared phase: the progress fraction holds at the settling share
# (0.3 s of 100.3 s, 0.003) until shear starts, so past 0.004 both are shearing.
for _ in $(seq 600); do
  [ "$(state "${ids[0]}")" = running ] && [ "$(state "${ids[1]}")" = running ] &&
    awk -v a="$(fraction "${ids[0]}")" -v b="$(fraction "${ids[1]}")" 'BEGIN {exit !(a > 0.004 && b > 0.004)}' && break
  sleep 1
done
rate() {  # progress fraction per second of job 0 over N seconds
  local f0 f1; f0=$(fraction "${ids[0]}"); sleep "$1"; f1=$(fraction "${ids[0]}")
  awk -v a="$f0" -v b="$f1" -v s="$1" 'BEGIN {printf "%.3g", (b - a) / s}'
}
quiet=$(rate "$secs")
echo "# $(nproc) cores, $(date -u +%F), two quick L2 dem jobs computing (1 thread each)"
echo "== wrk -t2 -c$conns -d${secs}s GET /v1/jobs/ID =="
wrk -t2 -c"$conns" -d"${secs}s" "$url/v1/jobs/${ids[0]}" | tee "$work/wrk.txt" &
wpid=$!
loaded=$(rate "$secs")
wait $wpid
echo "== wrk GET /v1/health =="
wrk -t2 -c"$conns" -d"${secs}s" "$url/v1/health" | grep -E "Requests/sec|Latency"
echo "job progress rate without load: $quiet /s, under the status load: $loaded /s"
