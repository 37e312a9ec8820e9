#!/usr/bin/env bash
# The eigenbasis at scale (issue 22's rows without a SciPy peer; bench/run_spectrum_bench.sh has
# the SciPy rows): for each row, `lapmesh spectrum` (cotan, Voronoi) on a mesh made by midpoint
# subdivision at benchmark time, with its split (read, assembly, factorisation, iterations), wall
# seconds and peak memory, then the same spectrum as a job of `lapmesh serve` through
# bench/job_memory.sh: the seconds from the job's start until its first 50 pairs are served (polled
# as the page polls) and its measured peak against the estimate the server reserves for
# --job-memory-mb. Prints a markdown table with the issue's targets beside the figures and the
# 1-minute load average before and after each row (2 cores: above ~1 the times are upper bounds;
# memory is not affected). OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE are unset, as for users.
#
#   bench/run_scale_bench.sh [--rows "MESH:K …"] [--precision float64|float32] [--no-job]
#
# MESH is a mesh of tests/data/meshes without .obj, or NAME-x4 / NAME-x16 / NAME-x64 for one, two
# or three midpoint subdivisions (bench/subdivide_obj.py). The default rows are the issue's:
#   stanford-bunny-x4:1000   k = 1000 on 139,122 vertices (the issue's ~134k)
#   nefertiti-x16:100        k = 100 on 799,506 vertices (the issue's ~692k, a scan subdivided twice)
#   stanford-bunny-x64:100   k = 100 on ~2.2M vertices (the 139k mesh subdivided twice)
# The first 50 pairs on the 692k-class mesh are the nefertiti-x16 row's job. Together they take
# minutes and ~8 GB on a quiet machine; a quick check of the script: --rows "spot-x4:50".
# --precision is the job's basis_precision; --no-job skips the server jobs.
set -euo pipefail
cd "$(dirname "$0")/.."
rows="stanford-bunny-x4:1000 nefertiti-x16:100 stanford-bunny-x64:100"
precision=float64
job=1
while [ $# -gt 0 ]; do
  case "$1" in
    --rows) rows=$2; shift 2 ;;
    --precision) precision=$2; shift 2 ;;
    --no-job) job=0; shift ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
lapmesh=build/cli/lapmesh
[ -x "$lapmesh" ] || { echo "build lapmesh first (scripts/setup.sh)" >&2; exit 2; }
test_data=$(pwd)/tests/data
work=$(mktemp -d /tmp/lapmesh-scale-bench-XXXXXX)
trap 'rm -rf "$work"' EXIT
python=${LAPMESH_PYTHON:-/usr/bin/python3}  # Debian's, with numpy (bench/subdivide_obj.py)
run() { env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "$@"; }
load() { cut -d' ' -f1 /proc/loadavg; }

# The issue's targets for its rows: seconds, peak GB, seconds to the first 50 pairs.
targets() {
  case "$1" in
    stanford-bunny-x4:1000) echo "25 1.5 -" ;;
    nefertiti-x16:100) echo "20 2.5 8" ;;
    stanford-bunny-x64:100) echo "75 6 -" ;;
    *) echo "- - -" ;;
  esac
}

mesh_file() {  # NAME or NAME-xN: prints the OBJ, made on first use
  local name=$1 base=${1%-x*} times=0
  case "$name" in
    *-x4) times=1 ;; *-x16) times=2 ;; *-x64) times=3 ;;
    *-x*) echo "unknown subdivision in $name (x4, x16 or x64)" >&2; exit 2 ;;
  esac
  local obj=$test_data/meshes/$base.obj
  [ -f "$obj" ] || { echo "no mesh $obj" >&2; exit 2; }
  if [ "$times" -gt 0 ]; then
    [ -f "$work/$name.obj" ] || "$python" bench/subdivide_obj.py "$obj" "$work/$name.obj" "$times"
    obj=$work/$name.obj
  fi
  echo "$obj"
}

echo "| mesh | vertices | k | read s | assembly s | factorisation s | iterations s | total s (target) | peak GB (target) | job: first 50 pairs s (target) | job peak MiB | estimate MiB | estimate vs peak | load before–after |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"
for row in $rows; do
  name=${row%%:*} k=${row#*:}
  obj=$(mesh_file "$name")
  read -r target_seconds target_gb target_first < <(targets "$row")
  load_before=$(load)
  start=$(date +%s.%N)
  # Its progress lines go to stderr; a failed run's last line is its error, printed in the row.
  if ! run "$lapmesh" spectrum "$obj" --k "$k" --json "$work/ours.json" 2>"$work/ours.err"; then
    echo "| $name | – | $k | failed: $(tail -n 1 "$work/ours.err") | | | | | | | | | | $load_before–$(load) |"
    continue
  fi
  wall=$(python3 -c "import time; print(time.time() - $start)")
  job_row="| – | – | – | – | – | – | – | – | – |"
  if [ "$job" = 1 ]; then
    LAPMESH_BINARY=$lapmesh run bench/job_memory.sh "$obj" "$k" "$precision" 0 50 > "$work/job.md"
    job_row=$(cat "$work/job.md")
  fi
  python3 - "$name" "$k" "$wall" "$work/ours.json" "$job_row" "$target_seconds" "$target_gb" \
    "$target_first" "$load_before" "$(load)" <<'PY'
import json, sys
name, k, wall, path, job_row, target_s, target_gb, target_first, before, after = sys.argv[1:]
ours = json.load(open(path))
s = ours["seconds"]
wall = float(wall)
# The CLI times assembly, factorisation and iterations; the rest of its wall time is reading and
# cleaning the mesh (and starting the process, writing the JSON: milliseconds).
read = wall - s["assembly"] - s["factorization"] - s["iterations"]
# job_memory.sh's row: mesh, vertices, k, precision, measured, reserved, vs, seconds, first, load.
cells = [c.strip() for c in job_row.strip().strip("|").split("|")]
measured, reserved, versus, first = cells[4], cells[5], cells[6], cells[8].removesuffix(" s")
def beside(figure, target):
    return figure if target == "-" else f"{figure} (≤ {target})"
print(f"| {name} | {ours['vertices']:,} | {k} | {read:.2f} | {s['assembly']:.2f} | "
      f"{s['factorization']:.2f} | {s['iterations']:.2f} | {beside(f'{wall:.1f}', target_s)} | "
      f"{beside(format(ours['peak_memory_mb'] * 2**20 / 1e9, '.2f'), target_gb)} | "
      f"{beside(first or '–', target_first)} | {measured} | {reserved} | {versus} | {before}–{after} |")
PY
done
