#!/usr/bin/env bash
# Builds the libFuzzer target for the glTF/GLB loader with clang-14 (ASan + UBSan, the whole core
# instrumented) and runs it for ${FUZZ_SECONDS:-60} s on the bundled low-resolution GLBs as seeds.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${FUZZ_BUILD_DIR:-$root/build-fuzz}
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++-14 -DSIGPARAM_BUILD_FUZZERS=ON -DSIGPARAM_BUILD_TESTS=OFF \
  -DSIGPARAM_BUILD_BENCH=OFF -DSIGPARAM_BUILD_SERVICE=OFF \
  "-DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer"
cmake --build "$build" --target fuzz_gltf -j "${JOBS:-$(nproc)}"
mkdir -p "$build/seed-gltf" "$build/corpus-gltf"
cp "$root"/tests/data/*low.glb "$build/seed-gltf/"
UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 "$build/fuzz_gltf" -max_total_time="${FUZZ_SECONDS:-60}" \
  -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 "$build/corpus-gltf" "$build/seed-gltf"
echo "fuzz_gltf: 1 passed, 0 failed"
