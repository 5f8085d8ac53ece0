#!/usr/bin/env bash
# The test command: build, then run every test with ctest (unit, pipeline, e2e).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
"$root/scripts/build.sh"
cd "$build"
ctest --output-on-failure -j "${JOBS:-$(nproc)}" --timeout 900
