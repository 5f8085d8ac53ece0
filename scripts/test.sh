#!/usr/bin/env bash
# The test command: the repository's own checks, then a build with every target (the options forced
# on, whatever an earlier command left in the CMake cache of ${BUILD_DIR:-build}), every ctest test
# (unit, pipeline, server, client, e2e, deploy), the Khronos glTF validator on baked samples and the
# glTF test assets, and ${FUZZ_SECONDS:-90} s of libFuzzer split across the fuzz targets. Each
# stage ends with "NAME: P passed, F failed" counted from what it ran (scripts/stages.sh adds them
# up); the last line is the total. Exits non-zero when anything failed, was skipped or not run, or
# when a stage ran nothing.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
# shellcheck source=scripts/stages.sh
source "$root/scripts/stages.sh"

stage python3 "$root/scripts/check-references.py"
stage python3 "$root/scripts/check-references.py" --self-test
stage python3 "$root/scripts/run-ctest.py" --self-test
stage "$root/scripts/stages.sh" --self-test
if step build env BUILD_DIR="$build" "$root/scripts/build.sh" -DSIGPARAM_BUILD_TESTS=ON \
  -DSIGPARAM_BUILD_BENCH=ON -DSIGPARAM_BUILD_SERVICE=ON -DSIGPARAM_BUILD_EXAMPLES=ON; then
  stage python3 "$root/scripts/run-ctest.py" "$build" --output-on-failure -j "${JOBS:-$(nproc)}" --timeout 900
  stage env BUILD_DIR="$build" "$root/scripts/validate-gltf.sh"
fi
stage "$root/scripts/fuzz.sh"
total
