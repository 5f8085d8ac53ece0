#!/usr/bin/env bash
# --uv keep / repack / optimize on targets that arrive with UVs of their own: the table of
# docs/RESULTS.md "UVs the target already has". The "authored" UVs are the geometric-stretch atlas
# sigparam makes for each bundled model at the size compared, with its 2-texel gutter
# (`--metric stretch`: charts and a uniform texel density that know nothing of the signal, as an
# unwrapper or an artist lays them out for that size); then each layout is baked at that size with
# both texel modes, 16-bit, measured on the same sample points.
# Usage: scripts/uv-layout-results.sh [SIZES...]   (default 256 512; uses ${BUILD_DIR:-build}/sigparam)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cli=${BUILD_DIR:-$root/build}/sigparam
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(256 512)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
field() { python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))' "$1" "$2"; }
echo "| model | size | texels | keep | repack | optimize | repack / keep | utilization keep / repack / optimize |"
echo "|---|---|---|---|---|---|---|---|"
for model in mushroom nefertiti lion-head fandisk; do
  high="$root/tests/data/$model-high.glb"
  for size in "${sizes[@]}"; do
    "$cli" bake "$root/tests/data/$model-low.glb" --signal "$high" --metric stretch --size "$size" --no-preview -q \
      -o "$out/authored"
    for texels in point lsq; do
      for uv in keep repack optimize; do
        "$cli" bake "$out/authored/result.glb" --signal "$high" --uv "$uv" --texels "$texels" --size "$size" \
          --bits 16 --no-preview -q -o "$out/$uv" 2>/dev/null
      done
      k=$(field "$out/keep/report.json" '"%.5f" % r["sae"]["measured"]')
      r=$(field "$out/repack/report.json" '"%.5f" % r["sae"]["measured"]')
      o=$(field "$out/optimize/report.json" '"%.5f" % r["sae"]["measured"]')
      u=$(for uv in keep repack optimize; do field "$out/$uv/report.json" '"%.2f" % r["utilization"]'; done | paste -sd/ - | sed 's#/# / #g')
      echo "| $model | $size | $texels | $k | $r | $o | $(python3 -c "print('%.2f' % ($r / $k))") | $u |"
    done
  done
done
