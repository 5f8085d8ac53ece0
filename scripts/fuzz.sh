#!/usr/bin/env bash
# Builds every libFuzzer target tests/fuzz/fuzz_<name>.cpp with clang-14 (ASan + UBSan, the whole core
# instrumented) and runs each on the seeds listed in tests/fuzz/fuzz_<name>.seeds (one path or glob
# per line, relative to the repository root; # comments). ${FUZZ_SECONDS:-90} s is the stage's total,
# split evenly across the targets (at least 10 s each): with the loader, its two decoders (Draco,
# meshopt) and the image decoder of textured sources, 22 s each, so that adding a target does not lengthen CI; raise FUZZ_SECONDS to fuzz
# longer. A target passes when it ran at least one input and found nothing; one that does not build,
# has no seed or stops on a finding fails (the input is kept as
# ${FUZZ_BUILD_DIR:-build-fuzz}/<target>-crash-*).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${FUZZ_BUILD_DIR:-$root/build-fuzz}
total=${FUZZ_SECONDS:-90}
targets=()
for src in "$root"/tests/fuzz/fuzz_*.cpp; do
  if [ -e "$src" ]; then targets+=("$(basename "$src" .cpp)"); fi
done
seconds=$((total / (${#targets[@]} > 0 ? ${#targets[@]} : 1)))
if [ "$seconds" -lt 10 ]; then seconds=10; fi
passed=0
failed=0
fail() {
  echo "fuzz: $1: FAILED: $2"
  failed=$((failed + 1))
}
if [ ${#targets[@]} = 0 ]; then
  echo "fuzz: no fuzz target under tests/fuzz"
elif ! cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++-14 -DSIGPARAM_BUILD_FUZZERS=ON -DSIGPARAM_BUILD_TESTS=OFF \
  -DSIGPARAM_BUILD_BENCH=OFF -DSIGPARAM_BUILD_SERVICE=OFF -DSIGPARAM_BUILD_EXAMPLES=OFF \
  "-DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer"; then
  for t in "${targets[@]}"; do fail "$t" "cmake could not configure $build"; done
else
  for t in "${targets[@]}"; do
    if ! cmake --build "$build" --target "$t" -j "${JOBS:-$(nproc)}"; then
      fail "$t" "does not build"
      continue
    fi
    seeds="$build/seed-$t"
    rm -rf "$seeds"
    mkdir -p "$seeds" "$build/corpus-$t"
    if [ -f "$root/tests/fuzz/$t.seeds" ]; then
      while read -r pattern; do
        case "$pattern" in "" | "#"*) continue ;; esac
        for f in "$root"/$pattern; do
          if [ -f "$f" ]; then cp "$f" "$seeds/"; fi
        done
      done <"$root/tests/fuzz/$t.seeds"
    fi
    n_seeds=$(find "$seeds" -type f | wc -l)
    if [ "$n_seeds" = 0 ]; then
      fail "$t" "no seed (tests/fuzz/$t.seeds lists none that exists)"
      continue
    fi
    log="$build/$t.log"
    if UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 "$build/$t" -max_total_time="$seconds" \
      -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 -artifact_prefix="$build/$t-" \
      "$build/corpus-$t" "$seeds" 2>&1 | tee "$log"; then
      runs=$(sed -n 's/^stat::number_of_executed_units: *\([0-9]*\).*/\1/p' "$log" | tail -n 1)
      if [ "${runs:-0}" -gt 0 ]; then
        echo "fuzz: $t: passed ($runs inputs in $seconds s from $n_seeds seeds)"
        passed=$((passed + 1))
      else
        fail "$t" "ran no input (see $log)"
      fi
    else
      fail "$t" "stopped on a finding (see $log and $build/$t-crash-*)"
    fi
  done
fi
echo "fuzz: $passed passed, $failed failed"
[ "$failed" = 0 ] && [ "$passed" -gt 0 ]
