#!/bin/bash
# SAE of the bundled models at 64-512 with each gutter rule (--gutter-rule footprint|bilinear), point
# and least-squares texels: object-space normals, 16 bits, one sample seed. Prints one line per bake:
#   model size texels rule charts utilization SAE bake-stage-seconds
# Usage: scripts/gutter-rule-results.sh [SEED]   (after scripts/build.sh; BUILD_DIR overrides build/)
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
CLI="${BUILD_DIR:-$ROOT/build}/sigparam"
SEED="${1:-1}"
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT
cell() {
  local m=$1 s=$2 t=$3 g=$4 d="$OUT/$1-$2-$3-$4"
  "$CLI" bake "$ROOT/tests/data/$m-low.glb" --signal "$ROOT/tests/data/$m-high.glb" --size "$s" --bits 16 \
    --normal-space object --texels "$t" --gutter-rule "$g" --seed "$SEED" --no-preview -q -o "$d"
  /usr/bin/python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print('$m $s $t $g', r['charts'], '%.3f' % r['utilization'], '%.5g' % r['sae']['measured'], '%.3f' % r['seconds']['bake'])" "$d/report.json"
}
export -f cell
export CLI SEED OUT ROOT
for m in lion-head mushroom nefertiti fandisk; do
  for s in 64 128 256 512; do
    for t in point lsq; do
      for g in footprint bilinear; do echo "$m $s $t $g"; done
    done
  done
done | xargs -P 2 -L 1 bash -c 'cell "$0" "$1" "$2" "$3"'
