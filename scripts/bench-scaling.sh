#!/usr/bin/env bash
# bench-scaling.sh: how a bake scales with the mesh and the threads (docs/BENCHMARKS.md, "Scaling").
#
#   scripts/bench-scaling.sh [BUILD_DIR]        (default build/, made by scripts/build.sh)
#
# Makes the larger inputs from the bundled models with build/sigparam_bench_models (Loop subdivision,
# reproducible, offline), bakes each at its size with --threads 1 and 2, and prints one table row per
# run, measured here and now: wall seconds and peak RSS (GNU time), report.json's per-stage seconds,
# and the peak RSS per target face. Environment:
#   CASES    which inputs (default "fandisk-l1 mushroom-l2"; fandisk-low is the bundled pair at
#            1024² (12,946 faces), mushroom-l1 mushroom-high subdivided once (18,432 faces) at
#            2048², fandisk-high-l1 fandisk-high subdivided once (828,544 faces) shot from its
#            next subdivision (3,314,176 faces, with --max-faces 4000000) at 4096², a minute
#            or two per run; add fandisk-high for the bundled
#            207k-face model as the target, shot from its own Loop subdivision (829k faces) at
#            4096², and mushroom-l3 for 295k target faces shot from a 1.18M-face source, several
#            minutes per run; nefertiti-l1 and nefertiti-l2 bake nefertiti-high subdivided once
#            (35,968 faces) and twice (143,872) as one chart (--charts components), shot from the
#            next subdivision, at 1024² and 2048²: the multiresolution hierarchy's cases)
#   THREADS  thread counts (default "1 2")
#   WORK     scratch directory for the models and outputs (default a fresh temporary directory)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
cases=${CASES:-fandisk-l1 mushroom-l2}
threads=${THREADS:-1 2}
work=${WORK:-$(mktemp -d /tmp/sigparam-scaling.XXXXXX)}
mkdir -p "$work"
cli=$build/sigparam
models=$build/sigparam_bench_models
for tool in "$cli" "$models"; do
  [[ -x $tool ]] || { echo "bench-scaling: $tool is missing (run scripts/build.sh)" >&2; exit 1; }
done
[[ -x /usr/bin/time ]] || { echo "bench-scaling: GNU time (/usr/bin/time) is missing (scripts/install-deps.sh installs it)" >&2; exit 1; }

# model NAME: make $work/NAME.glb once.  NAME = BASE-lLEVELS, BASE a bundled model's file stem.
model() {
  local name=$1 base=${1%-l*} levels=${1##*-l}
  [[ -s $work/$name.glb ]] || "$models" loop "tests/data/$base.glb" "$work/$name.glb" "$levels" >/dev/null
  echo "$work/$name.glb"
}

# A case: target, signal source and texture size.
declare -A target source size flags
target[fandisk-low]=tests/data/fandisk-low.glb; source[fandisk-low]=tests/data/fandisk-high.glb; size[fandisk-low]=1024
target[mushroom-l1]=mushroom-high-l1; source[mushroom-l1]=mushroom-high-l2;      size[mushroom-l1]=2048
target[fandisk-l1]=fandisk-low-l1;  source[fandisk-l1]=tests/data/fandisk-high.glb; size[fandisk-l1]=2048
target[mushroom-l2]=mushroom-high-l2; source[mushroom-l2]=mushroom-high-l3;      size[mushroom-l2]=2048
target[mushroom-l3]=mushroom-high-l3; source[mushroom-l3]=mushroom-high-l4;      size[mushroom-l3]=4096
target[fandisk-high]=tests/data/fandisk-high.glb; source[fandisk-high]=fandisk-high-l1; size[fandisk-high]=4096
target[fandisk-high-l1]=fandisk-high-l1; source[fandisk-high-l1]=fandisk-high-l2; size[fandisk-high-l1]=4096
target[nefertiti-l1]=nefertiti-high-l1; source[nefertiti-l1]=nefertiti-high-l2; size[nefertiti-l1]=1024
target[nefertiti-l2]=nefertiti-high-l2; source[nefertiti-l2]=nefertiti-high-l3; size[nefertiti-l2]=2048
flags[nefertiti-l1]="--charts components"; flags[nefertiti-l2]="--charts components"
flags[fandisk-high-l1]="--max-faces 4000000"

printf '%-12s %8s %6s %3s %8s %8s %7s %7s %7s %7s %7s %7s %7s %9s %8s\n' \
  case faces size thr wall_s load signal charts tensors param pack bake eval peak_MB KB/face
for c in $cases; do
  [[ -n ${target[$c]:-} ]] || { echo "bench-scaling: unknown case '$c' (fandisk-low, mushroom-l1, fandisk-l1, mushroom-l2, mushroom-l3, fandisk-high, fandisk-high-l1, nefertiti-l1, nefertiti-l2)" >&2; exit 1; }
  low=${target[$c]}
  [[ $low == */* ]] || low=$(model "$low")
  src=${source[$c]}
  [[ $src == */* ]] || src=$(model "$src")
  for t in $threads; do
    out=$work/out-$c-t$t
    rm -rf "$out"
    /usr/bin/time -f '%e %M' -o "$work/time.txt" \
      "$cli" bake "$low" --signal "$src" --size "${size[$c]}" --threads "$t" ${flags[$c]:-} -q -o "$out"
    read -r wall rss_kb <"$work/time.txt"
    python3 - "$c" "${size[$c]}" "$t" "$wall" "$rss_kb" "$out/report.json" <<'EOF'
import json, sys
c, size, t, wall, rss_kb, path = sys.argv[1:]
r = json.load(open(path))
s = r["seconds"]
stages = [s.get(k, 0.0) for k in ("load", "signal", "charts", "tensors", "param", "pack", "bake", "eval")]
faces = r["faces"]
print("%-12s %8d %6s %3s %8.1f %s %9.0f %8.2f" % (c, faces, size, t, float(wall),
      " ".join("%7.2f" % x for x in stages), int(rss_kb) / 1024, int(rss_kb) / faces))
EOF
  done
done
echo "bench-scaling: models and outputs in $work"
