#!/usr/bin/env bash
# Supersampling a textured source (--supersample): the base colour of mushroom-high-textured.glb
# (tests/assets: a 512² procedural texture on the high mesh's planar UVs) baked onto mushroom-low at
# each size with S = 1..4 and the automatic choice, point and least-squares texels, 8-bit, seed 1:
# the table of docs/RESULTS.md "Supersampling textured sources".
# Usage: scripts/supersample-results.sh [SIZES...]   (default 64 128 256 512; uses ${BUILD_DIR:-build})
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
cli=$build/sigparam
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(64 128 256 512)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
bash "$root/tests/assets/make-assets.sh" "$build/make_gltf_assets" "$root/tests/data" "$out/assets" >/dev/null
field() { python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))' "$1" "$2"; }
echo "| size | texels | S = 1 | 2 | 3 | 4 | automatic (S) |"
echo "|---|---|---|---|---|---|---|"
for size in "${sizes[@]}"; do
  for texels in point lsq; do
    row="| $size | $texels |"
    for s in 1 2 3 4 0; do
      "$cli" bake "$root/tests/data/mushroom-low.glb" --signal "$out/assets/mushroom-high-textured.glb" \
        --signal-kind basecolor --size "$size" --texels "$texels" --supersample "$s" --no-preview -q -o "$out/b"
      sae=$(field "$out/b/report.json" '"%.5f" % r["sae"]["measured"]')
      if [ "$s" = 0 ]; then sae="$sae ($(field "$out/b/report.json" 'r["supersample"]'))"; fi
      row="$row $sae |"
    done
    echo "$row"
  done
done
