#!/usr/bin/env bash
# Reading benchmark: `lapmesh info` (read, clean, report) on a large OBJ and on the same mesh as
# binary PLY, for this build and, with --old, another build's binary, alternating one run of each
# per round so both see the same load; and bench_read's split of this build's first (cold) run
# (read_mesh_file, clean, report, as one `lapmesh info` process does them). Prints a markdown
# table with wall and CPU (user + system) seconds, best and median, MB/s of the file, peak RSS
# and the load average before and after each file's rounds.
#
#   bench/run_read_bench.sh [--mesh NAME-x16] [--old OTHER/build/cli/lapmesh] [--repeat N]
# NAME is a mesh of tests/data/meshes, midpoint-subdivided twice at benchmark time (-x16) or once
# (-x4); the default stanford-bunny-x16 is 557,164 vertices in a 58 MB OBJ. N rounds (default 5):
# the 2-core VM is shared and its runs drift; OpenBLAS overrides (OPENBLAS_CORETYPE /
# OPENBLAS_L2_SIZE) are unset on both sides.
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

# Wall and CPU (user + system) seconds and peak RSS (MB) of one run of `BINARY info FILE`.
one_info() {
  { /usr/bin/time -f "%e %U %S %M" env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE \
    "$1" info "$2" >/dev/null; } 2>&1 | awk '{ printf "%s %.2f %.0f\n", $1, $2 + $3, $4 / 1024 }'
}
# "best median" of a column of numbers.
best_median() {
  sort -g | awk '{ v[NR] = $1 } END { m = NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2;
    printf "%s %s\n", v[1], m }'
}

echo "| file | MB | build | info wall s best (median) | info CPU s best (median) | info MB/s (best) | peak MB | read s (CPU) | clean s (CPU) | report s (CPU) | load |"
echo "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---|"
builds="this"
[ -n "$old" ] && builds="old this"
for file in "$work/$mesh.obj" "$work/$mesh.ply"; do
  mb=$(awk -v b="$(stat -c %s "$file")" 'BEGIN { printf "%.1f", b / 1e6 }')
  before=$(load)
  # The builds alternate, one run each per round, so both see the same load.
  for _ in $(seq "$repeat"); do
    for build in $builds; do
      binary=$lapmesh
      [ "$build" = old ] && binary=$old
      one_info "$binary" "$file" >>"$work/$build.times"
    done
  done
  after=$(load)
  for build in $builds; do
    read -r wall_best wall_median < <(awk '{ print $1 }' "$work/$build.times" | best_median)
    read -r cpu_best cpu_median < <(awk '{ print $2 }' "$work/$build.times" | best_median)
    read -r _ peak < <(awk '{ print $3 }' "$work/$build.times" | best_median)
    rm "$work/$build.times"
    split_cols="– | – | –"
    if [ "$build" = this ]; then
      # bench_read's first (cold) run of each step, as in one `lapmesh info` process.
      json=$(run "$split" "$file" 1)
      split_cols=$(echo "$json" | "$python" -c 'import json, sys
j = json.load(sys.stdin)["first"]
print("%.3f (%.3f) | %.3f (%.3f) | %.3f (%.3f)" % (j["read_s"], j["read_cpu_s"],
      j["clean_s"], j["clean_cpu_s"], j["report_s"], j["report_cpu_s"]))')
    fi
    rate=$(awk -v mb="$mb" -v s="$wall_best" 'BEGIN { printf "%.0f", mb / s }')
    echo "| $(basename "$file") | $mb | $build | $wall_best ($wall_median) | $cpu_best ($cpu_median) | $rate | $peak | $split_cols | $before–$after |"
  done
done
