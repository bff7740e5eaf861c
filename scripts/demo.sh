#!/usr/bin/env bash
# Installs, builds and runs the main job on the bundled sample: a density-controlled quad mesh of
# data/human_face_5k.obj with twice the density around the nose (data/sample_spec.json).
# Results go to out/: face_quads.obj, report.json, trace.json, svg/{domain,convergence}.svg.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$(nproc)" --target otquad
mkdir -p out
./build/cli/otquad run data/human_face_5k.obj --spec data/sample_spec.json -o out/face_quads.obj \
  --report out/report.json --trace out/trace.json --svg out/svg
echo "results in $(pwd)/out"
