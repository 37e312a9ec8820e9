#!/usr/bin/env bash
# Installs everything lapmesh needs (Debian packages, npm packages) and builds it into build/.
# Idempotent and quick when nothing changed. Environment:
#   LAPMESH_BUILD_DIR  build directory (default build)
#   LAPMESH_CMAKE_ARGS extra arguments for the first configure
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  cmake g++ make pkg-config git ca-certificates
  libeigen3-dev libspectra-dev libsuitesparse-dev libopenblas-dev
  libopenmesh-dev libtinygltf-dev libdraco-dev
  libcpp-httplib-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev
  python3
  chromium fonts-liberation
)
command -v node >/dev/null 2>&1 || packages+=(nodejs)
command -v npm >/dev/null 2>&1 || packages+=(npm)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if [ -f package-lock.json ] && { [ ! -d node_modules ] || [ package-lock.json -nt node_modules/.package-lock.json ]; }; then
  echo "setup: npm ci"
  npm ci --no-audit --no-fund --loglevel=error
fi

build_dir=${LAPMESH_BUILD_DIR:-build}
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  # shellcheck disable=SC2086
  cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release ${LAPMESH_CMAKE_ARGS:-}
fi
cmake --build "$build_dir" -j "$(nproc)"
