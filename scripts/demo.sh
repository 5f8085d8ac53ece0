#!/usr/bin/env bash
# The main job, end to end: install the Debian packages, build, start a local sigparam-server, bake a
# bundled sample (mushroom: low-resolution target, normals of the high-resolution mesh) through it with
# the CLI, and write result.glb, texture.png, preview.png and report.json to ${OUT:-out/mushroom}.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
out=${OUT:-$root/out/mushroom}
port=${PORT:-50051}
if [ "$(id -u)" = 0 ] || command -v sudo >/dev/null 2>&1; then
  "$root/scripts/install-deps.sh"
fi
# A lean build into build/ (the README's build/sigparam): the server and the CLI without the tests,
# benchmarks and examples, which scripts/test.sh turns back on in the same directory.
BUILD_DIR="$build" "$root/scripts/build.sh" -DSIGPARAM_BUILD_SERVICE=ON -DSIGPARAM_BUILD_TESTS=OFF \
  -DSIGPARAM_BUILD_BENCH=OFF -DSIGPARAM_BUILD_EXAMPLES=OFF
data_dir=$(mktemp -d)
"$build/server/sigparam-server" --listen "127.0.0.1:$port" --data-dir "$data_dir" --workers 2 &
server=$!
trap 'kill -TERM $server 2>/dev/null; wait $server 2>/dev/null; rm -rf "$data_dir"' EXIT
for _ in $(seq 1 50); do
  "$build/sigparam" health --server "127.0.0.1:$port" >/dev/null 2>&1 && break
  sleep 0.2
done
"$build/sigparam" bake "$root/tests/data/mushroom-low.glb" --signal "$root/tests/data/mushroom-high.glb" \
  --size 512 --server "127.0.0.1:$port" -o "$out"
echo "outputs in $out:"
ls -l "$out"
