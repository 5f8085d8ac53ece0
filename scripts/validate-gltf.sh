#!/usr/bin/env bash
# Bakes the bundled samples with the CLI, and a scene with a node hierarchy made from one of them
# (scripts/make-hierarchy-sample.py), and validates every result.glb with the Khronos glTF
# validator; fails on any validator error. Uses ${BUILD_DIR:-build}/sigparam.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cli=${BUILD_DIR:-$root/build}/sigparam
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
data="$root/tests/data"
"$cli" bake "$data/mushroom-low.glb" --signal "$data/mushroom-high.glb" --size 256 -q -o "$out/mushroom"
"$cli" bake "$data/nefertiti-low.glb" --signal "$data/nefertiti-high.glb" --size 256 --bits 16 -q -o "$out/nefertiti"
"$cli" bake "$data/fandisk-low.glb" --signal "$data/fandisk-high.glb" --size 1024 -q -o "$out/fandisk"
python3 "$root/scripts/make-hierarchy-sample.py" "$data/mushroom-low.glb" "$out/scene.glb"
"$cli" bake "$out/scene.glb" --size 256 -q -o "$out/hierarchy"
if grep -q "node hierarchy not kept" "$out/hierarchy/report.json"; then
  echo "validate-gltf: the hierarchy sample's result.glb lost its node hierarchy" >&2
  exit 1
fi
files=("$out/scene.glb" "$out"/*/result.glb)
node "$root/scripts/validate-gltf.js" "${files[@]}"
echo "validate-gltf: ${#files[@]} passed, 0 failed"
