#!/usr/bin/env bash
# Runs the whole pipeline on scan variants the project was not tuned on (bench/make_scan_variants.py:
# other crops, jagged boundaries, noise, units, anisotropic scale, coarse sampling), both layouts
# ("rectangle" and "auto"), uniform rho and a 9:1 nose bump, and prints one markdown row per run.
# A crash or a hang shows as its own row ("killed by signal", "timed out"): there should be none.
#   bench/unseen_scans.sh [BUILD_DIR] [VARIANT_DIR]      (variants made from ../shared meshes if absent)
#   OTQUAD_LAYOUTS="auto" runs only those layouts (default: "rectangle auto")
set -uo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
dir="${2:-${TMPDIR:-/tmp}/otquad_scan_variants}"
data="${OTQUAD_SHARED_DATA:-../shared/data}"
bin="$build/bench/bench_pipeline"
if ! ls "$dir"/*.obj >/dev/null 2>&1; then
  sources=()
  for m in alex_face_21k camelhead_11k chinese_lion_17k cowhead_15k face_modelled_26k human_brain_48k lion_8k; do
    [[ -f "$data/meshes/$m.obj" ]] && sources+=("$data/meshes/$m.obj")
  done
  if [[ ${#sources[@]} -eq 0 ]]; then echo "no shared meshes under $data: nothing to vary" >&2; exit 0; fi
  /usr/bin/python3 bench/make_scan_variants.py "$dir" "${sources[@]}" >&2 || exit 1
fi
"$bin" --header
for m in "$dir"/*.obj; do
  for layout in ${OTQUAD_LAYOUTS:-rectangle auto}; do
    for bump in 0 8; do
      timeout 600 "$bin" "$m" --layout "$layout" --bump "$bump"
      rc=$?
      name=$(basename "$m")
      if [[ $rc -eq 124 ]]; then echo "| $name | timed out (600 s), layout $layout, bump $bump |"
      elif [[ $rc -gt 128 ]]; then echo "| $name | killed by signal $((rc - 128)), layout $layout, bump $bump |"
      fi
    done
  done
done
