#!/usr/bin/env bash
# Reading benchmark: `lapmesh info` (read, clean, report) on a large OBJ and on the same mesh as
# binary PLY, for this build and, with --old, another build's binary in the same run; and
# bench_read's split of this build's time (bytes, parse, clean, report). Prints a markdown table
# with MB/s of the file and the load average before and after each row.
#
#   bench/run_read_bench.sh [--mesh NAME-x16] [--old OTHER/build/cli/lapmesh] [--repeat N]
# NAME is a mesh of tests/data/meshes, midpoint-subdivided twice at benchmark time (-x16) or once
# (-x4); the default stanford-bunny-x16 is 557,164 vertices in a 58 MB OBJ. Each time is the
# best of N runs (default 5), taken because the 2-core VM is shared and its runs drift; OpenBLAS
# overrides (OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE) are unset on both sides.
set -euo pipefail
cd "$(dirname "$0")/.."
mesh=stanford-bunny-x16
old=
repeat=5
while [ $# -gt 0 ]; do
  case "$1" in
    --mesh) mesh=$2; shift 2 ;;
    --old) old=$2; shift 2 ;;
    --repeat) repeat=$2; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
lapmesh=build/cli/lapmesh
split=build/bench/bench_read
[ -x "$lapmesh" ] && [ -x "$split" ] || { echo "build lapmesh and bench_read first" >&2; exit 2; }
work=$(mktemp -d /tmp/lapmesh-read-bench-XXXXXX)
trap 'rm -rf "$work"' EXIT
python=${LAPMESH_PYTHON:-/usr/bin/python3}  # Debian's, with python3-numpy
run() { env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "$@"; }
load() { cut -d' ' -f1 /proc/loadavg; }

base=${mesh%-x*}
case "$mesh" in
  *-x16) times=2 ;;
  *-x4) times=1 ;;
  *) times=0 ;;
esac
"$python" bench/subdivide_obj.py "tests/data/meshes/$base.obj" "$work/$mesh.obj" "$times"
run "$lapmesh" convert "$work/$mesh.obj" "$work/$mesh.ply" >/dev/null 2>&1

# Best wall and CPU (user + system) seconds of N runs of `BINARY info FILE`.
best_info() {
  local binary=$1 file=$2 best_wall=1e9 best_cpu=1e9 wall cpu
  for _ in $(seq "$repeat"); do
    read -r wall cpu < <( { /usr/bin/time -f "%e %U %S" env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE \
      "$binary" info "$file" >/dev/null; } 2>&1 |
      awk '{ print $1, $2 + $3 }')
    best_wall=$(awk -v a="$best_wall" -v b="$wall" 'BEGIN { print (b < a ? b : a) }')
    best_cpu=$(awk -v a="$best_cpu" -v b="$cpu" 'BEGIN { print (b < a ? b : a) }')
  done
  echo "$best_wall $best_cpu"
}

echo "| file | MB | build | info wall s | info CPU s | info MB/s | parse s (CPU) | parse MB/s | clean s (CPU) | report s (CPU) | load |"
echo "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---|"
for file in "$work/$mesh.obj" "$work/$mesh.ply"; do
  mb=$(awk -v b="$(stat -c %s "$file")" 'BEGIN { printf "%.1f", b / 1e6 }')
  builds="this"
  [ -n "$old" ] && builds="old this"
  for build in $builds; do
    binary=$lapmesh
    [ "$build" = old ] && binary=$old
    before=$(load)
    read -r wall cpu < <(best_info "$binary" "$file")
    split_cols="– | – | – | –"
    if [ "$build" = this ]; then
      json=$(run "$split" "$file" "$repeat")
      split_cols=$(echo "$json" | "$python" -c 'import json, sys
j = json.load(sys.stdin)
print("%.3f (%.3f) | %.0f | %.3f (%.3f) | %.3f (%.3f)" % (j["parse_s"], j["parse_cpu_s"], j["parse_mb_per_s"],
      j["clean_s"], j["clean_cpu_s"], j["report_s"], j["report_cpu_s"]))')
    fi
    rate=$(awk -v mb="$mb" -v s="$wall" 'BEGIN { printf "%.0f", mb / s }')
    echo "| $(basename "$file") | $mb | $build | $wall | $cpu | $rate | $split_cols | $before–$(load) |"
  done
done
