#!/usr/bin/env bash
# Several maps in one atlas (--maps normal,basecolor) against each map in an atlas of its own at the
# same size, and against the other map's atlas (what one UV set for both gives without --maps: the
# map baked with --uv keep --texels point onto the other's result.glb): the table of docs/RESULTS.md
# "Several maps, one atlas". Sources: MODEL-high-textured.glb of the glTF test assets (the
# high-resolution mesh with a planar projection and a procedural baseColorTexture:
# tests/assets/make_gltf_assets.cpp), made here. 8-bit, point texels, seed 1.
# Usage: scripts/maps-results.sh [SIZES...]   (default 256 512; uses ${BUILD_DIR:-build})
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
cli=$build/sigparam
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(256 512)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
bash "$root/tests/assets/make-assets.sh" "$build/make_gltf_assets" "$root/tests/data" "$out/assets" >/dev/null
sae() { python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); print("%.5f" % (r["maps"][int(sys.argv[2])]["sae"]["measured"] if len(sys.argv) > 2 else r["sae"]["measured"]))' "$@"; }
echo "| model | size | normal: shared | own atlas | basecolor's atlas | basecolor: shared | own atlas | normal's atlas | charts shared / normal / basecolor |"
echo "|---|---|---|---|---|---|---|---|---|"
for model in mushroom nefertiti lion-head; do
  low="$root/tests/data/$model-low.glb"
  high="$out/assets/$model-high-textured.glb"
  for size in "${sizes[@]}"; do
    common=(--size "$size" --no-preview -q)
    "$cli" bake "$low" --signal "$high" --maps normal,basecolor "${common[@]}" -o "$out/both"
    "$cli" bake "$low" --signal "$high" --signal-kind normal "${common[@]}" -o "$out/normal"
    "$cli" bake "$low" --signal "$high" --signal-kind basecolor "${common[@]}" -o "$out/basecolor"
    "$cli" bake "$out/basecolor/result.glb" --signal "$high" --signal-kind normal --uv keep --texels point \
      "${common[@]}" -o "$out/normal-in-basecolor" 2>/dev/null
    "$cli" bake "$out/normal/result.glb" --signal "$high" --signal-kind basecolor --uv keep --texels point \
      "${common[@]}" -o "$out/basecolor-in-normal" 2>/dev/null
    charts=$(for d in both normal basecolor; do python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["charts"])' "$out/$d/report.json"; done | paste -sd/ - | sed 's#/# / #g')
    echo "| $model | $size | $(sae "$out/both/report.json" 0) | $(sae "$out/normal/report.json") | $(sae "$out/normal-in-basecolor/report.json") | $(sae "$out/both/report.json" 1) | $(sae "$out/basecolor/report.json") | $(sae "$out/basecolor-in-normal/report.json") | $charts |"
  done
done
