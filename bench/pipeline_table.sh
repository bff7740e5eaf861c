#!/usr/bin/env bash
# Runs bench_pipeline on every shared disk mesh (uniform rho and a 9:1 nose bump, tolerance 1e-3
# and 1e-6), one process per run, and prints the markdown table used in BENCHMARKS.md.
#   bench/pipeline_table.sh [BUILD_DIR] [MESH...]      (OTQUAD_LAYOUT=ogrid|auto: that layout)
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"; shift || true
bin="$build/bench/bench_pipeline"
meshes=("$@")
if [[ ${#meshes[@]} -eq 0 ]]; then
  data="${OTQUAD_SHARED_DATA:-../shared/data}"
  mapfile -t meshes < <(ls "$data"/meshes/*.obj "$data"/meshes/*.obj.gz 2>/dev/null | sort)
fi
"$bin" --header
for m in "${meshes[@]}"; do
  for tol in 1e-3 1e-6; do
    "$bin" "$m" --tolerance "$tol" --layout "${OTQUAD_LAYOUT:-rectangle}" || true
    "$bin" "$m" --tolerance "$tol" --bump 8 --layout "${OTQUAD_LAYOUT:-rectangle}" || true
  done
done
