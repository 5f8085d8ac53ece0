#!/usr/bin/env bash
# The SAE of this build's defaults against another build's, on the bundled models at 256 and 512,
# mean over three sample seeds (issue 15's "no quality lost": within 3 % or better).
#
# Usage: scripts/quality-against.sh OLD_SIGPARAM [BITS] [EXTRA_NEW_FLAGS...]
#   OLD_SIGPARAM  the `sigparam` binary of the other build (e.g. a worktree of an older commit)
#   BITS          8 (default, the bake's default) or 16
#   EXTRA...      flags for this build only, e.g. --normal-space object when the other build
#                 predates tangent-space maps (it then bakes object-space normals)
# This build's binary is $BUILD_DIR/sigparam (an absolute path; default the repository's build/).
# Prints one row per model and size: the mean SAE of each build over seeds 1-3, their ratio, and
# each seed's ratio.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
old="${1:?usage: scripts/quality-against.sh OLD_SIGPARAM [BITS] [EXTRA_NEW_FLAGS...]}"
bits="${2:-8}"
shift $(( $# >= 2 ? 2 : 1 ))
new="${BUILD_DIR:-$root/build}/sigparam"
[ -x "$old" ] || { echo "not an executable: $old" >&2; exit 2; }
[ -x "$new" ] || { echo "not built: $new" >&2; exit 2; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

sae() {  # BINARY OUT MODEL SIZE SEED [FLAGS...]
  local bin="$1" out="$2" m="$3" s="$4" seed="$5"
  shift 5
  "$bin" bake "$root/tests/data/$m-low.glb" --signal "$root/tests/data/$m-high.glb" --size "$s" \
    --bits "$bits" --seed "$seed" --threads 2 -q -o "$out" "$@" >/dev/null
  python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['sae']['measured'])" "$out/report.json"
}

echo "| model | size | old SAE (mean of 3 seeds) | new SAE | new / old | per seed |"
echo "|---|---:|---:|---:|---:|---|"
for m in lion-head mushroom nefertiti fandisk; do
  for s in 256 512; do
    olds=() news=()
    for seed in 1 2 3; do
      olds+=("$(sae "$old" "$work/old" "$m" "$s" "$seed")")
      news+=("$(sae "$new" "$work/new" "$m" "$s" "$seed" --no-preview "$@")")
    done
    python3 - "$m" "$s" "${olds[@]}" "${news[@]}" <<'EOF'
import sys
m, s = sys.argv[1], sys.argv[2]
v = [float(x) for x in sys.argv[3:]]
old, new = v[:3], v[3:]
mo, mn = sum(old) / 3, sum(new) / 3
per = ", ".join(f"{n / o:.3f}" for o, n in zip(old, new))
print(f"| {m} | {s} | {mo:.5g} | {mn:.5g} | {mn / mo:.3f} | {per} |")
EOF
  done
done
