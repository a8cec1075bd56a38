#!/usr/bin/env bash
# The container image and the systemd unit, exercised without a Docker engine or systemd: the
# install rules the image's build stage runs, the runtime package list its runtime stage
# installs (it must cover every library the binary links), the configuration the image sets
# through SEGSCALE_* variables, the example config file, and the unit's paths.
# Usage: image_steps_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1 build=$2
tmp=$(mktemp -d)
pid=
cleanup() { [ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# 1. The build stage's install step lays out bin/, etc/ and share/doc/.
cmake --install "$build" --prefix "$tmp/opt" >/dev/null
bin=$tmp/opt/bin/segscale
[ -x "$bin" ] || fail "cmake --install put no bin/segscale"
[ -f "$tmp/opt/etc/segscale/segscale.conf" ] || fail "no etc/segscale/segscale.conf"
[ -f "$tmp/opt/share/doc/segscale/segscale.service" ] || fail "no share/doc/segscale unit"
echo "ok install layout"
# The image copies the tree; a local build folder's CMake cache would break its build stage.
grep -qx 'build\*/' "$src/.dockerignore" || fail ".dockerignore does not exclude build*/"

# 2. Every library the binary needs directly comes from a runtime package (libc6 and
#    libgcc-s1 are essential on every Debian system).
mapfile -t runtime < <(bash "$src/deploy/setup.sh" --print-runtime-packages)
allowed=" ${runtime[*]} libc6 libgcc-s1 "
while read -r lib; do
  # A sanitizer build (CI's second pass) links the sanitizer runtimes; an image never ships one.
  case $lib in libasan.so* | libubsan.so* | liblsan.so* | libtsan.so*) continue ;; esac
  path=$(ldconfig -p | awk -v l="$lib" '$1 == l && !p { print $NF; p = 1 }')
  [ -n "$path" ] || fail "cannot resolve $lib"
  pkg=$(dpkg -S "$(readlink -f "$path")" 2>/dev/null || dpkg -S "$path")
  pkg=${pkg%%:*}
  [[ "$allowed" == *" $pkg "* ]] || fail "$lib comes from $pkg, not in setup.sh's runtime list"
done < <(readelf -d "$bin" | sed -n 's/.*NEEDED.*\[\(.*\)\]/\1/p')
echo "ok runtime packages cover the binary's libraries"

# 3. The image configures the daemon with the ENV lines of its Dockerfile only.
# Below Linux's ephemeral range (32768 and up): a port there failed to bind once, taken by a
# client socket of daemon.e2e running beside this test; apart from daemon.e2e's (20000 to
# 25999).
port=$((26000 + $$ % 6000))
mapfile -t envs < <(sed -n '/^ENV /,/^[^ ]/p' "$src/deploy/Dockerfile" |
  grep -o 'SEGSCALE_[A-Z_]*=[^ \\]*')
[ ${#envs[@]} -ge 3 ] || fail "Dockerfile sets no SEGSCALE_ variables"
mkdir -p "$tmp/data"
env "${envs[@]}" SEGSCALE_LISTEN=127.0.0.1:$port SEGSCALE_DATA="$tmp/data" \
  "$bin" serve 2>"$tmp/serve.log" &
pid=$!
for _ in $(seq 50); do curl -fsS "http://127.0.0.1:$port/v1/health" >"$tmp/h" 2>/dev/null && break; sleep 0.2; done
grep -q '"status":"ok"' "$tmp/h" || fail "no health from the image's configuration: $(cat "$tmp/serve.log")"
grep -q '"workers":2' "$tmp/h" || fail "SEGSCALE_WORKERS from the Dockerfile not applied: $(cat "$tmp/h")"
[ -f "$tmp/data/catalog.sqlite" ] || fail "SEGSCALE_DATA not applied"
kill -TERM "$pid"; wait "$pid" || fail "daemon did not exit 0 on SIGTERM"
pid=
echo "ok image environment: health, workers, data folder, clean SIGTERM"

# 4. The example config file is valid as installed (flags override its listen and data).
"$bin" serve --config "$tmp/opt/etc/segscale/segscale.conf" --listen 127.0.0.1:$port \
  --data "$tmp/data" 2>"$tmp/serve.log" &
pid=$!
for _ in $(seq 50); do curl -fsS "http://127.0.0.1:$port/v1/health" >"$tmp/h" 2>/dev/null && break; sleep 0.2; done
grep -q '"workers":2' "$tmp/h" || fail "example config not applied: $(cat "$tmp/serve.log")"
kill -TERM "$pid"; wait "$pid" || fail "daemon did not exit 0 on SIGTERM"
pid=
echo "ok example config"

# 5. The unit starts the installed binary with the installed config.
unit=$src/deploy/segscale.service
exec_start=$(sed -n 's/^ExecStart=//p' "$unit")
[[ "$exec_start" == "/usr/local/bin/segscale serve --config /usr/local/etc/segscale/segscale.conf"* ]] ||
  fail "ExecStart does not match the install layout: $exec_start"
for key in DynamicUser=yes StateDirectory=segscale ProtectSystem=strict NoNewPrivileges=yes; do
  grep -qx "$key" "$unit" || fail "unit lacks $key"
done
if command -v systemd-analyze >/dev/null; then systemd-analyze verify "$unit" 2>&1 | grep -v -e "not found" -e "is not executable" || true; fi
echo "ok systemd unit"
