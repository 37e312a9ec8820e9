#!/usr/bin/env bash
# Sets up and runs every test: the format and lint check (clang-format, Prettier, ESLint), the Release build's CTest
# suite (unit, CLI, server and browser tests), then the same tests built with AddressSanitizer +
# UBSan, then the container test (tests/docker: the image built from a clean checkout, run and
# driven, and the compose replicas).
#   LAPMESH_SANITIZE=0     skip the sanitizer build (for quick local loops)
#   LAPMESH_DOCKER_TESTS=0 skip the container test; =1 fail when Docker cannot run; by default it
#                          runs when it can (root or sudo: it installs Docker and starts dockerd)
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh
echo "== format"
scripts/format.sh --check
echo "== tests (Release)"
ctest --test-dir build -j "$(nproc)" --output-on-failure

if [ "${LAPMESH_SANITIZE:-1}" != "0" ]; then
  echo "== tests (AddressSanitizer + UBSan)"
  LAPMESH_BUILD_DIR=build-asan \
    LAPMESH_CMAKE_ARGS="-DLAPMESH_SANITIZE=ON -DLAPMESH_BENCHMARKS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo" \
    scripts/setup.sh
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir build-asan -j "$(nproc)" --output-on-failure
fi

if [ "${LAPMESH_DOCKER_TESTS:-auto}" != "0" ]; then
  echo "== container test (Docker)"
  LAPMESH_DOCKER_TESTS=${LAPMESH_DOCKER_TESTS:-auto} tests/docker/run_container_test.sh
fi
