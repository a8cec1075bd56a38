#!/usr/bin/env bash
# One script installs every dependency segscale needs from Debian 12's packages, then configures
# and builds the project. The README's commands, CI and the container image all call it, so a
# missing install step shows up everywhere at once.
#
# Environment (all optional):
#   SEGSCALE_BUILD_DIR   build folder (default: build)
#   SEGSCALE_BUILD_TYPE  CMake build type (default: Release)
#   SEGSCALE_SANITIZE    ON to build with AddressSanitizer + UndefinedBehaviorSanitizer
#   SEGSCALE_SKIP_APT    1 to skip the package step (e.g. inside a prepared image)
#   SEGSCALE_REFERENCE   1 to also install LIGGGHTS and LAMMPS (only the benchmarks need them)
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libhdf5-dev hdf5-tools libcpp-httplib-dev nlohmann-json3-dev libsqlite3-dev
  libgtest-dev libgmock-dev libcli11-dev libsundials-dev libssl-dev libbrotli-dev zlib1g-dev
  gnuplot-nox curl
)
if [ "${SEGSCALE_REFERENCE:-0}" = 1 ]; then
  packages+=(liggghts lammps)
fi

if [ "${SEGSCALE_SKIP_APT:-0}" != 1 ]; then
  missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing ${missing[*]}" >&2
    sudo_cmd=()
    [ "$(id -u)" = 0 ] || sudo_cmd=(sudo)
    "${sudo_cmd[@]}" apt-get update -q
    DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
  fi
fi

build_dir="${SEGSCALE_BUILD_DIR:-build}"
cmake -S . -B "$build_dir" -G Ninja \
  -DCMAKE_BUILD_TYPE="${SEGSCALE_BUILD_TYPE:-Release}" \
  -DSEGSCALE_SANITIZE="${SEGSCALE_SANITIZE:-OFF}" >/dev/null
cmake --build "$build_dir" -j "$(nproc)"
