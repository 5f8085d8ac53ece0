#!/usr/bin/env bash
# The test command: build, run every test with ctest (unit, pipeline, server, client, deploy), validate
# baked samples with the Khronos glTF validator, and fuzz the glTF loader for 60 s.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
"$root/scripts/build.sh"
(cd "$build" && ctest --output-on-failure -j "${JOBS:-$(nproc)}" --timeout 900)
BUILD_DIR="$build" "$root/scripts/validate-gltf.sh"
"$root/scripts/fuzz.sh"
