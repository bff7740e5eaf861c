#!/usr/bin/env bash
# Installs, builds and starts the otquad service on 127.0.0.1:8080 with its embedded store in
# ./otquad-data (SQLite + job folders). Extra arguments go to otquad-server (see --help).
# Submit the bundled sample from another shell with the curl session in the README.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$(nproc)" --target otquad otquad-server
exec ./build/server/otquad-server --listen 127.0.0.1:8080 --data-dir ./otquad-data "$@"
