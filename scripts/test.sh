#!/usr/bin/env bash
# Builds otquad and runs the whole test suite.
#   scripts/test.sh [BUILD_DIR] [extra cmake args...]
# e.g. scripts/test.sh build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DOTQUAD_SANITIZE=ON
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir="${1:-build}"
shift || true
jobs="${OTQUAD_JOBS:-$(nproc)}"
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build "$build_dir" -j "$jobs"
ctest --test-dir "$build_dir" --output-on-failure -j "$jobs" ${OTQUAD_CTEST_ARGS:-}
