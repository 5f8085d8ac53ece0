#!/usr/bin/env bash
# Installs every Debian package sigparam needs to build, test and run.
# Usage: sudo scripts/install-deps.sh [--runtime]   (idempotent; as root or via sudo)
set -euo pipefail

build_pkgs=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libeigen3-dev libcgal-dev libgmp-dev libmpfr-dev libboost-dev
  libtinygltf-dev libstb-dev nlohmann-json3-dev libpng-dev zlib1g-dev libjpeg-dev libdraco-dev libmeshoptimizer-dev
  libspdlog-dev libfmt-dev libcli11-dev libsqlite3-dev libssl-dev openssl
  libpqxx-dev postgresql
  libgrpc++-dev libgrpc-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libgtest-dev libgmock-dev libbenchmark-dev prometheus-cpp-dev
  yamllint python3-yaml
  clang-14 libclang-rt-14-dev
  python3 python3-grpcio python3-protobuf python3-matplotlib time
  chromium

)

SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
export DEBIAN_FRONTEND=noninteractive

missing=()
for p in "${build_pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "install-deps: all Debian packages present"
fi

# Node.js/npm: machines of this kind ship them; fall back to Debian's packages otherwise.
if ! command -v npm >/dev/null 2>&1; then
  $SUDO apt-get install -y -q --no-install-recommends nodejs npm
fi

# npm packages, pinned, in .tools/node: the Khronos glTF validator (gltf-validator, used by
# scripts/validate-gltf.sh), three.js (three, which scripts/render-normals.js and render-colors.js
# render results with in the chromium above) and gltfpack (the WASM build of meshoptimizer's gltfpack, which writes the
# EXT_meshopt_compression and KHR_mesh_quantization test assets: tests/assets/make-assets.sh; 0.18,
# the version of Debian's libmeshoptimizer-dev, whose decoders read what it writes).
root=$(cd "$(dirname "$0")/.." && pwd)
tools="$root/.tools/node"
for pkg in gltf-validator@2.0.0-dev.3.10 gltfpack@0.18.0 three@0.160.0; do
  name=${pkg%@*}
  version=${pkg##*@}
  if ! grep -q "\"version\": *\"$version\"" "$tools/node_modules/$name/package.json" 2>/dev/null; then
    echo "install-deps: installing $pkg into $tools"
    mkdir -p "$tools"
    npm install --no-audit --no-fund --loglevel=error --prefix "$tools" "$pkg"
  fi
done
