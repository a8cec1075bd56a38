#!/usr/bin/env bash
# One script installs every dependency segscale needs from Debian 12's packages, then configures
# and builds the project. The README's commands, CI and the container image all call it, so a
# missing install step shows up everywhere at once.
#
# Environment (all optional):
#   SEGSCALE_BUILD_DIR   build folder (default: build)
#   SEGSCALE_BUILD_TYPE  CMake build type (default: Release)
#   SEGSCALE_SANITIZE    ON to build with AddressSanitizer + UndefinedBehaviorSanitizer
#   SEGSCALE_NATIVE      ON to compile for this machine's CPU (faster DEM, not portable)
#   SEGSCALE_SKIP_APT    1 to skip the package step (e.g. inside a prepared image)
#   SEGSCALE_REFERENCE   1 to also install what the benchmarks compare against: LIGGGHTS,
#                        LAMMPS, SciPy (continuum), wrk (daemon load)
#   SEGSCALE_RUNTIME     1 to install only what the built binary needs to run, and build nothing
#                        (the container image's runtime stage)
#
# `bash deploy/setup.sh --print-runtime-packages` lists those runtime packages; a test checks
# that they cover every shared library the binary links.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libhdf5-dev hdf5-tools libcpp-httplib-dev nlohmann-json3-dev libsqlite3-dev
  libgtest-dev libgmock-dev libcli11-dev libsundials-dev libssl-dev libbrotli-dev zlib1g-dev
  gnuplot-nox curl valgrind
)
if [ "${SEGSCALE_REFERENCE:-0}" = 1 ]; then
  packages+=(liggghts lammps python3-scipy wrk)
fi
# What `segscale` links at run time (Debian 12 names), plus curl for the image's health check.
runtime_packages=(
  libstdc++6 libhdf5-103-1 libsqlite3-0 libsundials-cvode6 libsundials-nvecserial6
  libsundials-sunlinsol3 libsundials-sunmatrix4 libcpp-httplib0.11 libssl3
  libbrotli1 zlib1g ca-certificates curl
)
if [ "${1:-}" = --print-runtime-packages ]; then
  printf '%s\n' "${runtime_packages[@]}"
  exit 0
fi
if [ "${SEGSCALE_RUNTIME:-0}" = 1 ]; then
  packages=("${runtime_packages[@]}")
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

[ "${SEGSCALE_RUNTIME:-0}" = 1 ] && exit 0

build_dir="${SEGSCALE_BUILD_DIR:-build}"
cmake -S . -B "$build_dir" -G Ninja \
  -DCMAKE_BUILD_TYPE="${SEGSCALE_BUILD_TYPE:-Release}" \
  -DSEGSCALE_SANITIZE="${SEGSCALE_SANITIZE:-OFF}" \
  -DSEGSCALE_NATIVE="${SEGSCALE_NATIVE:-OFF}" >/dev/null
cmake --build "$build_dir" -j "$(nproc)"
