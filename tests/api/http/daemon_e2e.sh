#!/usr/bin/env bash
# End to end against a real daemon process on loopback: token, submit, poll, result,
# deduplication, bad inputs of every kind, 200 concurrent status requests, cancellation, and
# kill -9 during a running job followed by a restart that resumes it.
#   daemon_e2e.sh SEGSCALE_BINARY
set -uo pipefail
bin=$1
work=$(mktemp -d)
# Below Linux's ephemeral range (32768 and up), whose ports the clients' sockets take, many
# of them in TIME_WAIT after this test's requests; apart from deploy.image_steps' (26000 and
# up), which ctest may run at the same time.
port=$((20000 + RANDOM % 6000))
url=http://127.0.0.1:$port
echo "secret-token" > "$work/token"
fails=0 passes=0
check() {  # check NAME EXPECTED ACTUAL
  if [ "$2" = "$3" ]; then passes=$((passes + 1)); else echo "FAIL: $1: expected $2, got $3"; fails=$((fails + 1)); fi
}
start() {
  "$bin" serve --listen 127.0.0.1:$port --data "$work/data" --token-file "$work/token" --workers 2 \
    > "$work/serve.log" 2>&1 &
  pid=$!
  for _ in $(seq 100); do curl -s "$url/v1/health" > /dev/null && return; sleep 0.1; done
  echo "daemon did not start"; cat "$work/serve.log"; exit 1
}
code() { curl -s -o /dev/null -w '%{http_code}' "$@"; }
auth=(-H "Authorization: Bearer secret-token")
trap 'kill -9 $pid 2>/dev/null; rm -rf "$work"' EXIT
start

check "health without token" 200 "$(code "$url/v1/health")"
check "jobs without token" 401 "$(code "$url/v1/jobs")"
check "wrong token" 401 "$(code -H 'Authorization: Bearer nope' "$url/v1/jobs")"
check "openapi" 200 "$(code "${auth[@]}" "$url/v1/openapi.json")"
check "openapi scene schemas" "True True" "$(curl -s "${auth[@]}" "$url/v1/openapi.json" | python3 -c 'import json,sys; d=json.load(sys.stdin); s=d["components"]["schemas"]; print("dt_s" in s["DemOverrides"]["properties"], d["paths"]["/v1/jobs"]["post"]["requestBody"]["content"]["application/json"]["schema"]["$ref"] == "#/components/schemas/Scene")')"
check "presets" 200 "$(code "${auth[@]}" "$url/v1/presets")"

# Bad inputs: each a 4xx with a problem body, and the daemon keeps serving.
check "malformed json" 400 "$(code "${auth[@]}" -X POST -d '{bad' "$url/v1/jobs")"
check "unknown field" 400 "$(code "${auth[@]}" -X POST -d '{"kind":"continuum","phibar_s":0.5,"cellz":3}' "$url/v1/jobs")"
check "wrong type" 400 "$(code "${auth[@]}" -X POST -d '{"kind":"dem","preset":"L2","seed":"x"}' "$url/v1/jobs")"
check "unstable" 422 "$(code "${auth[@]}" -X POST -d '{"kind":"dem","preset":"S1","scale":"paper"}' "$url/v1/jobs")"
check "unknown id" 404 "$(code "${auth[@]}" "$url/v1/jobs/j0000000000000abcdef")"
check "path trick" 404 "$(code "${auth[@]}" "$url/v1/jobs/..%2F..%2Fetc")"
head -c 2000000 /dev/zero | tr '\0' ' ' > "$work/big.json"
check "huge body" 413 "$(code "${auth[@]}" -X POST --data-binary @"$work/big.json" "$url/v1/jobs")"
check "bad limit" 400 "$(code "${auth[@]}" "$url/v1/jobs?limit=0")"
problem_type=$(curl -s -o /dev/null -w '%{content_type}' "${auth[@]}" -X POST -d '{bad' "$url/v1/jobs")
check "problem content type" "application/problem+json" "$problem_type"

# A continuum job: submit (the client verb), wait, result; the same scene again deduplicates.
echo '{"kind":"continuum","phibar_s":0.25,"output_times_s":[0,5,10]}' > "$work/c.json"
id=$("$bin" submit "$work/c.json" --server "$url" --token secret-token | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
"$bin" wait "$id" --server "$url" --token secret-token > /dev/null
check "wait exit" 0 $?
check "result" 200 "$(code "${auth[@]}" "$url/v1/jobs/$id/result")"
check "result.h5" 200 "$(code "${auth[@]}" "$url/v1/jobs/$id/result.h5")"
again=$(curl -s "${auth[@]}" -X POST -d @"$work/c.json" "$url/v1/jobs" | python3 -c 'import json,sys; j=json.load(sys.stdin); print(j["id"], j["deduplicated"])')
check "deduplicated" "$id True" "$again"
rerun=$(curl -s "${auth[@]}" -X POST -d @"$work/c.json" "$url/v1/jobs?rerun=true" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
[ "$rerun" != "$id" ]; check "rerun makes a new job" 0 $?

# A dem job long enough to be running: 200 concurrent status requests, then kill -9.
cat > "$work/d.json" <<'JSON'
{"kind":"dem","preset":"L2","scale":"quick","seed":5,"overrides":{"length_m":0.01,"height_m":0.03,"settle_s":0.1,"duration_s":0.6,"sample_every_s":0.01}}
JSON
dem=$(curl -s "${auth[@]}" -X POST -d @"$work/d.json" "$url/v1/jobs" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
for _ in $(seq 100); do
  s=$(curl -s "${auth[@]}" "$url/v1/jobs/$dem" | python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])')
  [ "$s" = running ] && break; sleep 0.1
done
check "dem job running" running "$s"
ok=$(seq 200 | xargs -P 50 -I{} curl -s -o /dev/null -w '%{http_code}\n' "${auth[@]}" "$url/v1/jobs/$dem" | grep -c '^200$')
check "200 concurrent status requests" 200 "$ok"
# Killed once it is well into its shear (snapshots every 5 % of it), not after a fixed sleep:
# on a fast machine the job finished within the 4 s this test once slept, and nothing was
# resumed. Up to 60 s: a sanitizer build runs it several times slower.
for _ in $(seq 600); do
  read -r s frac < <(curl -s "${auth[@]}" "$url/v1/jobs/$dem" | python3 -c 'import json,sys; j=json.load(sys.stdin); print(j["state"], j["progress"]["fraction"])')
  [ "$s" != running ] && break
  python3 -c "import sys; sys.exit(0 if $frac >= 0.4 else 1)" && break
  sleep 0.1
done
check "dem job killed while running, past its first snapshots" running "$s"
kill -9 $pid; wait $pid 2>/dev/null
start
"$bin" wait "$dem" --server "$url" --token secret-token > "$work/dem.json"
check "dem job after kill -9 and restart" 0 $?
attempts=$(python3 -c 'import json; print(json.load(open("'"$work/dem.json"'"))["attempts"])')
check "resumed once, not lost or rerun" 2 "$attempts"
check "continuum job still there" 200 "$(code "${auth[@]}" "$url/v1/jobs/$id")"

# Cancellation of a running job stops it within a couple of seconds.
sed 's/"seed":5/"seed":6/; s/"duration_s":0.6/"duration_s":5/' "$work/d.json" > "$work/e.json"
long=$(curl -s "${auth[@]}" -X POST -d @"$work/e.json" "$url/v1/jobs" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
sleep 2
check "cancel" 202 "$(code "${auth[@]}" -X DELETE "$url/v1/jobs/$long")"
for _ in $(seq 50); do  # 5 s: a normal build stops in well under a second, a sanitizer build slower
  s=$(curl -s "${auth[@]}" "$url/v1/jobs/$long" | python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])')
  [ "$s" = cancelled ] && break; sleep 0.1
done
check "cancelled within 5 s" cancelled "$s"
check "metrics" 200 "$(code "${auth[@]}" "$url/v1/metrics")"
rate=$(curl -s "${auth[@]}" "$url/v1/metrics" | awk '$1 == "segscale_particle_steps_per_second" {print ($2 > 0)}')
check "throughput metric" 1 "$rate"

# A whole campaign, shrunk to tiny cells and one replica: 10 intruder + 3 mixture dem jobs,
# the analysis after the intruder jobs, a comparison after each mixture and the analysis.
check "bad campaign" 400 "$(code "${auth[@]}" -X POST -d '{"preset":"paper","replicas":0}' "$url/v1/campaigns")"
check "bad campaign override" 400 "$(code "${auth[@]}" -X POST -d '{"overrides":{"width_m":-1}}' "$url/v1/campaigns")"
# A bad analysis tolerance is refused before any of the campaign's dem jobs is queued.
alljobs() { curl -s "${auth[@]}" "$url/v1/jobs?limit=1000" | python3 -c 'import json,sys; print(len(json.load(sys.stdin)["jobs"]))'; }
before=$(alljobs)
check "campaign with a bad tolerance" 400 "$(code "${auth[@]}" -X POST -d '{"preset":"paper","replicas":1,"tolerance":-1}' "$url/v1/campaigns")"
check "nothing of the bad campaign queued" "$before" "$(alljobs)"
camp=$(curl -s "${auth[@]}" -X POST -d '{"preset":"paper","scale":"quick","replicas":1,"overrides":{"length_m":0.01,"height_m":0.05,"settle_s":0.05,"duration_s":0.05,"sample_every_s":0.01}}' "$url/v1/campaigns" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
for _ in $(seq 900); do
  cs=$(curl -s "${auth[@]}" "$url/v1/campaigns/$camp" | python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])')
  [ "$cs" = running ] || break; sleep 0.5
done
check "campaign succeeded" succeeded "$cs"
parts=$(curl -s "${auth[@]}" "$url/v1/campaigns/$camp" | python3 -c 'import json,sys; r=json.load(sys.stdin)["result"]; print("fits" in r, "validity" in r, sorted(r.get("mixtures", {})))')
check "campaign result" "True True ['M1', 'M2', 'M3']" "$parts"
# The report of that campaign: the table beside the paper's values, and the figures.
"$bin" report "$camp" --server "$url" --token secret-token --out "$work/report" > "$work/table" 2> "$work/report.log"
check "report exit code" 0 $?
check "report has the paper's pressure law" 1 "$(grep -c 'pressure .*7.75 +- 0.28' "$work/table")"
check "report has the mixtures" 3 "$(grep -cE '^  M[123] ' "$work/table")"
for fig in profiles trajectories mixtures; do
  check "figure $fig.svg" 1 "$(grep -c '<svg' "$work/report/$fig.svg" 2>/dev/null)"
done
check "report of an unknown campaign" 2 "$("$bin" report c0000000000000000000 --server "$url" --token secret-token > /dev/null 2>&1; echo $?)"
# The catalogue indexes every finished job's result files.
indexed=$(python3 -c "import sqlite3; c=sqlite3.connect('$work/data/catalog.sqlite'); print(c.execute(\"select count(*) from jobs j where j.state='succeeded' and not exists (select 1 from result_files r where r.job_id=j.id and r.kind='result.h5')\").fetchone()[0])")
check "result files indexed" 0 "$indexed"

kill -TERM $pid; wait $pid
check "clean shutdown on SIGTERM" 0 $?

# A full queue refuses with 503 and Retry-After: one worker busy, three jobs queued, max 3.
"$bin" serve --listen 127.0.0.1:$port --data "$work/full" --workers 1 --max-queued 3 > "$work/full.log" 2>&1 &
pid=$!
for _ in $(seq 100); do curl -s "$url/v1/health" > /dev/null && break; sleep 0.1; done
submit_seed() { sed "s/\"seed\":6/\"seed\":$1/" "$work/e.json" | curl -s -o /dev/null -X POST --data-binary @- "$url/v1/jobs"; }
njobs() { curl -s "$url/v1/jobs" | python3 -c 'import json,sys; print(len(json.load(sys.stdin)["jobs"]))'; }
for seed in 11 12; do submit_seed $seed; sleep 0.5; done
# A campaign that does not fit (two places free, it needs 18) is refused whole.
before=$(njobs)
check "campaign refused when the queue has too little room" 503 "$(code -X POST -d '{"preset":"paper","scale":"quick","replicas":1}' "$url/v1/campaigns")"
check "nothing of the refused campaign queued" "$before" "$(njobs)"
for seed in 13 14; do submit_seed $seed; done
full=$(sed 's/"seed":6/"seed":15/' "$work/e.json" | curl -s -o /dev/null -D - -X POST --data-binary @- "$url/v1/jobs" | tr -d '\r' | awk 'NR == 1 {c = $2} tolower($1) == "retry-after:" {r = $2} END {print c, r}')
check "queue full" "503 30" "$full"
kill -TERM $pid; wait $pid
echo "$passes passed, $fails failed"
[ "$fails" = 0 ]
