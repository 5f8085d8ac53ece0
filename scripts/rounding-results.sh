#!/usr/bin/env bash
# Quantization-aware rounding of 8-bit least-squares texels (--rounding aware, the default) against
# nearest rounding, with the 16-bit SAE of the same atlas as the floor without quantization: the
# table of docs/RESULTS.md "Quantization-aware rounding". Bundled pairs, --texels lsq, seed 1.
# Usage: scripts/rounding-results.sh [SIZES...]   (default 128 256 512; uses ${BUILD_DIR:-build}/sigparam)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cli=${BUILD_DIR:-$root/build}/sigparam
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(128 256 512)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
field() { python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))' "$1" "$2"; }
echo "| model | size | 8-bit nearest | 8-bit aware | aware / nearest | 16-bit | bake stage s, nearest / aware |"
echo "|---|---|---|---|---|---|---|"
for model in mushroom nefertiti lion-head fandisk; do
  for size in "${sizes[@]}"; do
    common=("$root/tests/data/$model-low.glb" --signal "$root/tests/data/$model-high.glb" --size "$size" --texels lsq
      --no-preview -q)
    "$cli" bake "${common[@]}" --rounding nearest -o "$out/nearest"
    "$cli" bake "${common[@]}" --rounding aware -o "$out/aware"
    "$cli" bake "${common[@]}" --bits 16 -o "$out/wide"
    n=$(field "$out/nearest/report.json" '"%.5f" % r["sae"]["measured"]')
    a=$(field "$out/aware/report.json" '"%.5f" % r["sae"]["measured"]')
    w=$(field "$out/wide/report.json" '"%.5f" % r["sae"]["measured"]')
    t=$(for d in nearest aware; do field "$out/$d/report.json" '"%.2f" % r["seconds"]["bake"]'; done | paste -sd/ - | sed 's#/# / #')
    echo "| $model | $size | $n | $a | $(python3 -c "print('%.2f' % ($a / $n))") | $w | $t |"
  done
done
