#!/usr/bin/env bash
# The measured SAE of a tangent-space normal map (decoded back to object space with result.glb's
# NORMAL and TANGENT, docs/FORMAT.md §6) next to the object-space map of the same atlas, per bundled
# model and size, 8 and 16 bits, and the same tangent-space map decoded with the MikkTSpace
# reference's per-pixel frame instead of three.js's (the one baked against; `sigparam eval --frame`):
# the table of docs/RESULTS.md "Tangent-space normal maps".
# Usage: scripts/normal-space-results.sh [SIZES...]   (default 256 512 1024; uses ${BUILD_DIR:-build}/sigparam)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cli=${BUILD_DIR:-$root/build}/sigparam
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(256 512 1024)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
sae() { python3 -c 'import json,sys; print("%.5f" % json.load(open(sys.argv[1]))["sae"]["measured"])' "$1"; }
echo "| model | size | bits | object space | tangent space (three.js frame) | ratio | decoded with the MikkTSpace frame |"
echo "|---|---|---|---|---|---|---|"
for model in mushroom nefertiti lion-head fandisk; do
  for size in "${sizes[@]}"; do
    for bits in 8 16; do
      for space in object tangent; do
        "$cli" bake "$root/tests/data/$model-low.glb" --signal "$root/tests/data/$model-high.glb" --size "$size" \
          --bits "$bits" --normal-space "$space" -q -o "$out/$space"
      done
      o=$(sae "$out/object/report.json")
      t=$(sae "$out/tangent/report.json")
      mikk=$("$cli" eval "$out/tangent/result.glb" --signal "$root/tests/data/$model-high.glb" --frame mikktspace --json |
        python3 -c 'import json,sys; print("%.5f" % json.load(sys.stdin)["sae_rms"])')
      echo "| $model | $size | $bits | $o | $t | $(python3 -c "print('%.2f' % ($t / $o))") | $mikk |"
    done
  done
done
