#!/usr/bin/env bash
# Makes the glTF test assets into OUT_DIR from the bundled models in DATA_DIR: make_gltf_assets
# writes the scene's plain forms and its Draco form, and mushroom-high-color.glb (a coloured source
# for colour bakes; see its file comment), then gltfpack 0.18 (the npm package
# scripts/install-deps.sh installs into .tools/node, pinned there) writes:
#   scene-quantized.glb       KHR_mesh_quantization with gltfpack's defaults: 14-bit integer
#                             positions dequantized by the node transforms, 8-bit normals, 12-bit
#                             texcoords dequantized by KHR_texture_transform
#   scene-quantized-vpn.glb   the same with normalized positions (-vpn)
#   scene-meshopt.glb         EXT_meshopt_compression on top of the quantization (-c)
#   scene-meshopt-cc.glb      its higher compression ratio (-cc)
#   scene-meshopt.gltf + .bin -c as a .gltf with an external buffer
# Deterministic: the same inputs give the same bytes. A missing tool fails (exit 1).
# Usage: tests/assets/make-assets.sh MAKE_GLTF_ASSETS DATA_DIR OUT_DIR
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
gltfpack="$root/.tools/node/node_modules/gltfpack/cli.js"
if [ $# != 3 ]; then
  echo "usage: $0 MAKE_GLTF_ASSETS DATA_DIR OUT_DIR" >&2
  exit 2
fi
if [ ! -f "$gltfpack" ]; then
  echo "make-assets: $gltfpack missing (scripts/install-deps.sh installs it)" >&2
  exit 1
fi
mkdir -p "$3"
"$1" "$2" "$3"
cd "$3"
pack() { node "$gltfpack" -i scene.glb "$@" >/dev/null; }
pack -o scene-quantized.glb
pack -o scene-quantized-vpn.glb -vpn
pack -o scene-meshopt.glb -c
pack -o scene-meshopt-cc.glb -cc
pack -o scene-meshopt.gltf -c
echo "make-assets: $(ls | wc -l) files in $3"
