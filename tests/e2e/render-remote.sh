#!/usr/bin/env bash
# A remote bake renders as the local one: starts a real sigparam-server on a free loopback port (the
# kernel's pick, --listen 127.0.0.1:0 --port-file), bakes LOW with the normals of HIGH at 512 through
# it (`sigparam bake --server`, which fetches the artifacts into OUT/remote) and locally with the
# same options (OUT/local), then renders both result.glb files with their own normal maps from six
# views (scripts/render-normals.js --same): every pixel must agree. The server is stopped with
# SIGTERM on any exit (killed if it has not exited 30 s later) and must exit 0 then; it runs under
# `timeout`, so that it cannot outlive a killed test by more than 10 minutes.
# Usage: tests/e2e/render-remote.sh SIGPARAM SIGPARAM_SERVER LOW.glb HIGH.glb OUT
set -euo pipefail
if [ $# != 5 ]; then
  echo "usage: $0 SIGPARAM SIGPARAM_SERVER LOW.glb HIGH.glb OUT" >&2
  exit 2
fi
root=$(cd "$(dirname "$0")/../.." && pwd)
cli=$1 server_bin=$2 low=$3 high=$4 out=$5
rm -rf "$out"
mkdir -p "$out"
data_dir=$(mktemp -d)
server=

# stop: SIGTERM to the server, up to 30 s for it to exit, then SIGKILL; returns its exit status.
stop() {
  local pid=$server status=0
  server=
  [ -n "$pid" ] || return 0
  kill -TERM "$pid" 2>/dev/null || true
  for _ in $(seq 1 300); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "$pid" 2>/dev/null; then
    echo "render-remote: the server did not exit 30 s after SIGTERM; killed" >&2
    kill -KILL "$pid" 2>/dev/null || true
  fi
  wait "$pid" || status=$?
  return "$status"
}
cleanup() {
  stop || true
  rm -rf "$data_dir"
}
trap cleanup EXIT
trap 'exit 1' INT TERM HUP

timeout -s TERM 600 "$server_bin" --listen 127.0.0.1:0 --port-file "$data_dir/port" --data-dir "$data_dir/store" \
  --workers 1 >"$out/server.log" 2>&1 &
server=$!
for _ in $(seq 1 300); do
  [ -s "$data_dir/port" ] && break
  kill -0 "$server" 2>/dev/null || { echo "render-remote: the server exited at start:" >&2; cat "$out/server.log" >&2; exit 1; }
  sleep 0.1
done
[ -s "$data_dir/port" ] || { echo "render-remote: the server wrote no port within 30 s" >&2; exit 1; }
address=127.0.0.1:$(cat "$data_dir/port")
echo "render-remote: sigparam-server (pid $server) serving on $address"
"$cli" health --server "$address"

options=(bake "$low" --signal "$high" --size 512 -q)
"$cli" "${options[@]}" --server "$address" -o "$out/remote"
"$cli" "${options[@]}" -o "$out/local"
for f in result.glb texture.png; do
  if cmp -s "$out/remote/$f" "$out/local/$f"; then echo "render-remote: $f: the same bytes"; else echo "render-remote: $f: the bytes differ"; fi
done
node "$root/scripts/render-normals.js" --same "$out/remote/result.glb" "$out/local/result.glb"

status=0
stop || status=$?
if [ "$status" != 0 ]; then
  echo "render-remote: the server exited with $status after SIGTERM (expected 0):" >&2
  tail -20 "$out/server.log" >&2
  exit 1
fi
echo "render-remote: the server exited 0 after SIGTERM"
