#!/usr/bin/env bash
# Sets up and runs every test: the Release build's CTest suite (unit, CLI, server and browser
# tests), then the same tests built with AddressSanitizer + UBSan.
#   LAPMESH_SANITIZE=0  skip the sanitizer build (for quick local loops)
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh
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
