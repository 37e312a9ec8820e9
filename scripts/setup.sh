#!/usr/bin/env bash
# Installs everything lapmesh needs (Debian packages, npm packages) and builds it into build/.
# Idempotent and quick when nothing changed.
#   scripts/setup.sh [packages] [npm] [build]   only these steps (default: all three, in order)
# Environment:
#   LAPMESH_BUILD_DIR  build directory (default build)
#   LAPMESH_CMAKE_ARGS extra arguments for the first configure
#   LAPMESH_TESTS=0    only what runs the service (the container's build stage): no test-only
#                      packages, no Python package (python/), `npm ci --omit=dev`, configured
#                      without tests, benchmarks and the Python package
#   LAPMESH_DOCKER=1   also Docker and what the container test needs (docker.io, docker-compose,
#                      debootstrap)
set -euo pipefail
cd "$(dirname "$0")/.."
steps=" ${*:-packages npm build} "
tests=${LAPMESH_TESTS:-1}

packages=(
  cmake g++ make pkg-config git ca-certificates
  libeigen3-dev libspectra-dev libsuitesparse-dev libopenblas-dev
  libopenmesh-dev libtinygltf-dev libdraco-dev
  libcpp-httplib-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev
  python3 clang-format
  chromium fonts-liberation
  pybind11-dev python3-dev python3-numpy python3-scipy python3-pytest python3-matplotlib
)
command -v node >/dev/null 2>&1 || packages+=(nodejs)
command -v npm >/dev/null 2>&1 || packages+=(npm)
# Needed only by the tests, benchmarks and their tools, and (the python3-* and pybind11 ones) by
# the Python package, which the service does not need.
test_only=" libgtest-dev libgmock-dev libbenchmark-dev python3 clang-format chromium 
  pybind11-dev python3-dev python3-numpy python3-scipy python3-pytest python3-matplotlib "
[ "${LAPMESH_DOCKER:-0}" = 1 ] && packages+=(docker.io docker-compose debootstrap)

missing=()
for p in "${packages[@]}"; do
  [ "$tests" = 0 ] && [[ $test_only == *" $p "* ]] && continue
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [[ $steps == *" packages "* ]] && [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

npm_args=(--no-audit --no-fund --loglevel=error)
[ "$tests" = 0 ] && npm_args+=(--omit=dev)
if [[ $steps == *" npm "* ]] && [ -f package-lock.json ] &&
   { [ ! -d node_modules ] || [ package-lock.json -nt node_modules/.package-lock.json ]; }; then
  echo "setup: npm ci ${npm_args[*]}"
  npm ci "${npm_args[@]}"
fi

if [[ $steps == *" build "* ]]; then
  build_dir=${LAPMESH_BUILD_DIR:-build}
  if [ ! -f "$build_dir/CMakeCache.txt" ]; then
    cmake_args=()
    [ "$tests" = 0 ] && cmake_args+=(-DLAPMESH_TESTS=OFF -DLAPMESH_BENCHMARKS=OFF -DLAPMESH_PYTHON=OFF)
    # shellcheck disable=SC2086
    cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release "${cmake_args[@]}" ${LAPMESH_CMAKE_ARGS:-}
  fi
  cmake --build "$build_dir" -j "$(nproc)"
fi
