#!/usr/bin/env bash
# Installs every Debian bookworm package otquad needs to build, test and run.
# Used by .ci/run, the README and docker/Dockerfile: keep this the only list.
#   scripts/install-deps.sh          build + test dependencies
#   scripts/install-deps.sh --runtime  only the shared libraries the binaries need
set -euo pipefail

build_pkgs=(
  build-essential cmake pkg-config ninja-build
  libeigen3-dev libopenmesh-dev libcgal-dev libgmp-dev libmpfr-dev
  libsuitesparse-dev libopenblas-dev libtbb-dev
  libcpp-httplib-dev nlohmann-json3-dev libspdlog-dev libfmt-dev
  libsqlite3-dev libvalijson-dev doctest-dev zlib1g-dev
  curl ca-certificates
)
runtime_pkgs=(
  libopenmesh1 libcholmod3 libopenblas0-pthread libtbb12 libgmp10 libmpfr6
  libcpp-httplib0.11 libspdlog1.10 libfmt9 libsqlite3-0 zlib1g ca-certificates curl
)

pkgs=("${build_pkgs[@]}")
if [[ "${1:-}" == "--runtime" ]]; then pkgs=("${runtime_pkgs[@]}"); fi

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends "${pkgs[@]}"
