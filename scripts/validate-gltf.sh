#!/usr/bin/env bash
# Bakes the bundled samples with the CLI, and a scene with a node hierarchy made from one of them
# (scripts/make-hierarchy-sample.py), makes the glTF assets of the tests (tests/assets), packs and
# bakes them (the coloured source as the colour signal of mushroom-low; onto their own UVs with --uv
# keep and repack), and validates each file
# with the Khronos glTF validator: one verdict per file, failed on any validator error or warning,
# on a bake that wrote no file, and for the hierarchy sample when its result lost the node
# hierarchy. Uses ${BUILD_DIR:-build}/sigparam and ${BUILD_DIR:-build}/make_gltf_assets.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cli=${BUILD_DIR:-$root/build}/sigparam
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
data="$root/tests/data"
passed=0
failed=0

# verdict NAME FILE [CHECK...]: validates FILE, and runs CHECK when given; one pass or one failure.
verdict() {
  local name=$1 file=$2
  shift 2
  if [ ! -f "$file" ]; then
    echo "validate-gltf: $name: FAILED: no $file"
    failed=$((failed + 1))
  elif node "$root/scripts/validate-gltf.js" "$file" && { [ $# = 0 ] || "$@"; }; then
    echo "validate-gltf: $name: passed"
    passed=$((passed + 1))
  else
    echo "validate-gltf: $name: FAILED"
    failed=$((failed + 1))
  fi
}
hierarchy_kept() {
  if grep -q "node hierarchy not kept" "$out/hierarchy/report.json"; then
    echo "validate-gltf: the hierarchy sample's result.glb lost its node hierarchy" >&2
    return 1
  fi
}

"$cli" bake "$data/mushroom-low.glb" --signal "$data/mushroom-high.glb" --size 256 -q -o "$out/mushroom" || true
verdict mushroom "$out/mushroom/result.glb"
"$cli" bake "$data/nefertiti-low.glb" --signal "$data/nefertiti-high.glb" --size 256 --bits 16 -q \
  -o "$out/nefertiti" || true
verdict nefertiti "$out/nefertiti/result.glb"
"$cli" bake "$data/fandisk-low.glb" --signal "$data/fandisk-high.glb" --size 1024 -q -o "$out/fandisk" || true
verdict fandisk "$out/fandisk/result.glb"
python3 "$root/scripts/make-hierarchy-sample.py" "$data/mushroom-low.glb" "$out/scene.glb" || true
verdict "hierarchy input" "$out/scene.glb"
if [ -f "$out/scene.glb" ]; then "$cli" bake "$out/scene.glb" --size 256 -q -o "$out/hierarchy" || true; fi
verdict "hierarchy result" "$out/hierarchy/result.glb" hierarchy_kept
# The glTF assets made from the bundled models (tests/assets/make-assets.sh, as the tests read them):
# each asset, the GLB `sigparam pack` makes of scene.gltf, and the result of baking each form.
assets="$out/assets"
bash "$root/tests/assets/make-assets.sh" "${BUILD_DIR:-$root/build}/make_gltf_assets" "$data" "$assets" >/dev/null || true
forms=(scene.gltf scene.glb scene-embedded.gltf scene-draco.glb scene-meshopt.glb scene-meshopt-cc.glb
  scene-meshopt.gltf scene-quantized.glb scene-quantized-vpn.glb)
for f in "${forms[@]}"; do verdict "asset $f" "$assets/$f"; done
verdict "asset mushroom-high-color.glb" "$assets/mushroom-high-color.glb"
"$cli" bake "$data/mushroom-low.glb" --signal "$assets/mushroom-high-color.glb" --signal-kind color --size 256 -q \
  -o "$out/mushroom-color" || true
verdict "colour bake of mushroom" "$out/mushroom-color/result.glb"
"$cli" pack "$assets/scene.gltf" -o "$out/packed.glb" || true
verdict "sigparam pack scene.gltf" "$out/packed.glb"
for f in "${forms[@]}"; do
  "$cli" bake "$assets/$f" --size 128 -q -o "$out/bake-$f" || true
  verdict "bake of $f" "$out/bake-$f/result.glb"
done
# A textured source: scene.gltf's own base-colour texture moved onto its new atlas (--signal-kind basecolor).
"$cli" bake "$assets/scene.gltf" --signal-kind basecolor --size 128 -q -o "$out/basecolor" || true
verdict "basecolor bake of scene.gltf" "$out/basecolor/result.glb"
# Two maps in one atlas from a textured source (--maps): result.glb with a normalTexture and a
# baseColorTexture, both embedded; and the source itself.
verdict "asset mushroom-high-textured.glb" "$assets/mushroom-high-textured.glb"
"$cli" bake "$data/mushroom-low.glb" --signal "$assets/mushroom-high-textured.glb" --maps normal,basecolor --size 128 \
  -q -o "$out/maps" || true
verdict "--maps normal,basecolor bake of mushroom" "$out/maps/result.glb"
# Its own UVs (stacked and mirrored islands: a planar projection): kept as they are, and its islands
# repacked (--uv keep / repack), from the glTF and from the quantized GLB (UVs after their
# KHR_texture_transform).
for f in scene.gltf scene-quantized.glb; do
  for uv in keep repack; do
    "$cli" bake "$assets/$f" --uv "$uv" --size 128 -q -o "$out/uv-$uv-$f" 2>/dev/null || true
    verdict "--uv $uv bake of $f" "$out/uv-$uv-$f/result.glb"
  done
done
# One atlas per material (--atlas-per material): the scene's two materials each with a texture of
# its own (embedded, and beside the file with --external-textures; and two maps each), each
# material's slot naming a different image.
own_textures() {
  python3 - "$1" "$2" <<'PY'
import json, struct, sys
data = open(sys.argv[1], 'rb').read()
length = struct.unpack_from('<I', data, 12)[0]
doc = json.loads(data[20:20 + length])
slot = sys.argv[2]
def image(m):
    info = m.get('pbrMetallicRoughness', {}).get('baseColorTexture') if slot == 'base-color' else m.get('normalTexture')
    return doc['textures'][info['index']]['source']
images = [image(m) for m in doc['materials']]
if len(images) != 2 or len(set(images)) != 2:
    sys.exit('validate-gltf: materials do not each name their own texture: %s' % images)
PY
}
for extra in "" "--external-textures" "--maps normal,basecolor"; do
  name="per-material${extra// /}"
  "$cli" bake "$assets/scene.gltf" --atlas-per material $extra --size 128 -q -o "$out/$name" 2>/dev/null || true
  verdict "--atlas-per material $extra bake of scene.gltf" "$out/$name/result.glb" own_textures "$out/$name/result.glb" normal
done
"$cli" bake "$assets/scene.gltf" --atlas-per material --signal-kind basecolor --uv keep --size 128 -q \
  -o "$out/per-material-keep" 2>/dev/null || true
verdict "--atlas-per material --uv keep basecolor bake of scene.gltf" "$out/per-material-keep/result.glb" \
  own_textures "$out/per-material-keep/result.glb" base-color
echo "validate-gltf: $passed passed, $failed failed"
[ "$failed" = 0 ] && [ "$passed" -gt 0 ]
