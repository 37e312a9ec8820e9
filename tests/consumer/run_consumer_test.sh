#!/usr/bin/env bash
# Installs the build tree BUILD into a temporary prefix, builds tests/consumer against it with
# find_package(lapmesh) and runs it. Extra arguments go to the consumer's CMake configure.
set -euo pipefail
build=$1
shift
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
cmake -S "$(dirname "$0")" -B "$work/build" -DCMAKE_PREFIX_PATH="$work/prefix" "$@" >/dev/null
cmake --build "$work/build" >/dev/null
# The consumer sees only the installed tree: no header of the source tree is on its path.
! grep -rq -- "$(cd "$(dirname "$0")/../.." && pwd)/core" "$work/build/CMakeFiles" 2>/dev/null ||
  { echo "consumer build refers to the source tree" >&2; exit 1; }
"$work/build/consumer"
