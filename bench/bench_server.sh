#!/usr/bin/env bash
# Service benchmarks of otquad-server (prints a markdown table):
#   1. overhead of the service next to the CLI on the same job (POST .. succeeded vs `otquad run`)
#   2. GET /v1/jobs/{id} requests/s with wrk while a job runs
#   3. resident memory of an idle server
# usage: bench/bench_server.sh [BUILD_DIR] [MESH] [SPEC_JSON]
#   defaults: build, data/human_face_5k.obj, {"quads": {"target_count": 4000}}
# Needs curl and wrk (apt-get install -y wrk; a bench tool, not a build dependency).
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
mesh="${2:-data/human_face_5k.obj}"
spec_text="${3:-{\"quads\": {\"target_count\": 4000\}\}}"
server="$build/server/otquad-server"
cli="$build/cli/otquad"
work=$(mktemp -d)
trap 'kill $pid 2>/dev/null || true; wait $pid 2>/dev/null || true; rm -rf "$work"' EXIT
printf '%s' "$spec_text" > "$work/spec.json"
port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
base="http://127.0.0.1:$port"

"$server" --listen "127.0.0.1:$port" --data-dir "$work/data" --workers 1 --log-level warn &
pid=$!
for _ in $(seq 100); do curl -fs "$base/healthz" >/dev/null 2>&1 && break; sleep 0.05; done
sleep 0.5
idle_rss_kb=$(awk '/VmRSS/ {print $2}' /proc/$pid/status)

now() { date +%s.%N; }
# 1. CLI vs service on the same job (best of 3 each).
cli_best=1e9; svc_best=1e9; run_best=1e9; core_best=1e9
have_cli=1
"$cli" run "$mesh" --spec "$work/spec.json" -o "$work/cli.obj" >/dev/null 2>&1 || have_cli=0
for _ in $(seq "${RUNS:-3}"); do
  if [[ $have_cli == 1 ]]; then
    t0=$(now); "$cli" run "$mesh" --spec "$work/spec.json" -o "$work/cli.obj" >/dev/null; t1=$(now)
    cli_best=$(echo "$t1 - $t0" | bc -l | awk -v b=$cli_best '{print ($1<b)?$1:b}')
  fi
  t0=$(now)
  id=$(curl -fs -F "mesh=@$mesh" -F "spec=<$work/spec.json" "$base/v1/jobs" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
  # The event stream ends with the job (no polling delay in the measurement).
  curl -fsN "$base/v1/jobs/$id/events" >/dev/null
  curl -fs "$base/v1/jobs/$id/result?format=obj" -o "$work/svc.obj"
  t1=$(now)
  svc_best=$(echo "$t1 - $t0" | bc -l | awk -v b=$svc_best '{print ($1<b)?$1:b}')
  running=$(curl -fs "$base/v1/jobs/$id" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["timings"]["running_s"])')
  run_best=$(echo "$running" | awk -v b=$run_best '{print ($1<b)?$1:b}')
  core=$(curl -fs "$base/v1/jobs/$id/report" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["seconds"]["total"])')
  core_best=$(echo "$core" | awk -v b=$core_best '{print ($1<b)?$1:b}')
done
# Without the CLI's `run` command, compare with the pipeline's own time in the same process.
reference=$cli_best; reference_name="CLI"
if [[ $have_cli == 0 ]]; then reference=$core_best; reference_name="pipeline seconds.total (CLI run unavailable)"; fi
overhead=$(echo "($svc_best - $reference) / $reference * 100" | bc -l)

# 2. GET /v1/jobs/{id} while a (longer) job runs on the one worker.
slow_spec='{"quads": {"target_count": 200000}, "solver": {"tolerance": 1e-9, "max_iterations": 10000}}'
printf '%s' "$slow_spec" > "$work/slow.json"
busy=$(curl -fs -F "mesh=@$mesh" -F "spec=<$work/slow.json" "$base/v1/jobs" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
sleep 1
state=$(curl -fs "$base/v1/jobs/$busy" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])')
rps=$(wrk -t2 -c32 -d10s "$base/v1/jobs/$id" | awk '/Requests\/sec/ {print $2}')
state_after=$(curl -fs "$base/v1/jobs/$busy" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])')
curl -fs -X DELETE "$base/v1/jobs/$busy" >/dev/null || true

echo "| measure | value |"
echo "|---|---|"
verts=$( (case "$mesh" in *.gz) zcat "$mesh";; *) cat "$mesh";; esac) | grep -c '^v ')
echo "| mesh | $mesh ($verts vertices) |"
echo "| spec | $spec_text |"
if [[ $have_cli == 1 ]]; then printf '| CLI \`otquad run\` wall (best of %s) | %.3f s |\n' "${RUNS:-3}" "$cli_best"; fi
printf '| pipeline report seconds.total in the service (best) | %.3f s |\n' "$core_best"
printf '| service POST -> done -> result downloaded (best of %s) | %.3f s |\n' "${RUNS:-3}" "$svc_best"
printf '| service job running_s (best of %s) | %.3f s |\n' "${RUNS:-3}" "$run_best"
printf '| service overhead vs %s | %.1f %% |\n' "$reference_name" "$overhead"
echo "| GET /v1/jobs/{id} with wrk -t2 -c32 -d10s (busy job: $state -> $state_after) | $rps req/s |"
echo "| idle server RSS | $((idle_rss_kb / 1024)) MiB ($idle_rss_kb kB) |"
echo "| cores | $(nproc) |"
