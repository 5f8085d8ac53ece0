#!/usr/bin/env bash
# The counting of the test command (scripts/test.sh sources this file).
#   stage CMD...   runs CMD, shows its output, and adds the counts of its last line, which must read
#                  "NAME: P passed, F failed". A stage that exits non-zero without counting a
#                  failure, whose last line is not such a count, or that passes nothing counts as one
#                  failure: a stage that tests nothing fails.
#   step NAME CMD...  runs a step that counts nothing (the build); its failure is one failure.
#   total          prints each stage's counts, then "test: N passed, M failed"; returns non-zero
#                  unless M = 0 and N > 0.
# Run directly with --self-test, it checks these rules on stages whose outcome is known.
set -euo pipefail

total_passed=0
total_failed=0
failed_stages=()
stage_counts=()

stage() {
  local log rc=0 last p=0 f=0 name="$*"
  log=$(mktemp)
  "$@" 2>&1 | tee "$log" || rc=$?
  last=$(tail -n 1 "$log")
  rm -f "$log"
  if [[ $last =~ ^([^:]+):\ ([0-9]+)\ passed,\ ([0-9]+)\ failed$ ]]; then
    name=${BASH_REMATCH[1]}
    p=${BASH_REMATCH[2]}
    f=${BASH_REMATCH[3]}
  fi
  if [ "$f" = 0 ] && { [ "$rc" != 0 ] || [ "$p" = 0 ]; }; then
    f=1
  fi
  stage_counts+=("$name: $p passed, $f failed")
  total_passed=$((total_passed + p))
  total_failed=$((total_failed + f))
  if [ "$f" != 0 ]; then failed_stages+=("$name"); fi
  return 0
}

step() {
  local name=$1
  shift
  if "$@"; then return 0; fi
  total_failed=$((total_failed + 1))
  failed_stages+=("$name")
  stage_counts+=("$name: 0 passed, 1 failed")
  return 1
}

total() {
  local s
  for s in "${stage_counts[@]+"${stage_counts[@]}"}"; do echo "test:   $s"; done
  for s in "${failed_stages[@]+"${failed_stages[@]}"}"; do echo "test: FAILED: $s"; done
  echo "test: $total_passed passed, $total_failed failed"
  [ "$total_failed" = 0 ] && [ "$total_passed" -gt 0 ]
}

self_test() {
  local passed=0 failed=0
  # check WHAT EXPECTED_LAST_LINE EXPECTED_STATUS STAGE_OR_STEP_COMMANDS...: runs the commands in a
  # subshell with fresh counts, then total, and compares total's last line and status.
  check() {
    local what=$1 want_line=$2 want_rc=$3 out rc=0
    shift 3
    out=$(total_passed=0 total_failed=0 failed_stages=() stage_counts=(); for c in "$@"; do eval "$c" >/dev/null || true; done
          total) || rc=$?
    if [ "$(tail -n 1 <<<"$out")" = "$want_line" ] && [ "$rc" = "$want_rc" ]; then
      echo "  ok   $what"
      passed=$((passed + 1))
    else
      echo "  FAIL $what: got '$(tail -n 1 <<<"$out")' status $rc, expected '$want_line' status $want_rc"
      failed=$((failed + 1))
    fi
  }
  check "counts add up" "test: 5 passed, 0 failed" 0 \
    "stage echo 'a: 3 passed, 0 failed'" "stage echo 'b: 2 passed, 0 failed'"
  check "a failed count is kept" "test: 2 passed, 1 failed" 1 \
    "stage sh -c 'echo \"a: 2 passed, 1 failed\"; exit 1'"
  check "exit 1 without a count is one failure" "test: 3 passed, 1 failed" 1 \
    "stage echo 'a: 3 passed, 0 failed'" "stage sh -c 'echo crashed; exit 1'"
  check "exit 1 with 0 failed counted is one failure" "test: 4 passed, 1 failed" 1 \
    "stage sh -c 'echo \"a: 4 passed, 0 failed\"; exit 2'"
  check "a stage that passes nothing fails" "test: 0 passed, 1 failed" 1 \
    "stage echo 'ctest: 0 passed, 0 failed'"
  check "a stage whose last line is no count fails" "test: 0 passed, 1 failed" 1 \
    "stage sh -c 'echo \"a: 1 passed, 0 failed\"; echo done'"
  check "a failed step is one failure" "test: 1 passed, 1 failed" 1 \
    "stage echo 'a: 1 passed, 0 failed'" "step build false"
  check "nothing run fails" "test: 0 passed, 0 failed" 1
  echo "stages self-test: $passed passed, $failed failed"
  [ "$failed" = 0 ] && [ "$passed" -gt 0 ]
}

if [ "${BASH_SOURCE[0]}" = "$0" ]; then
  if [ "${1:-}" = --self-test ]; then self_test; else echo "usage: $0 --self-test" >&2; exit 2; fi
fi
