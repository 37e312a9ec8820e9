#!/usr/bin/env bash
# The working memory of one spectrum job in `lapmesh serve` against what the server reserves for
# it (spectrum_job_bytes, server/service.h; docs/http-api.md#memory): the process's peak resident
# memory during the job (VmHWM, reset just before it through /proc/PID/clear_refs) over its
# resident memory before it (mesh uploaded and cached, nothing else), and the reservation read
# from /metrics while the job runs. Memory is not affected by the machine's load; time is.
#
#   bench/job_memory.sh MESH.obj K [float64|float32] [SUBDIVISIONS]
#
# SUBDIVISIONS midpoint-subdivides the mesh first (bench/subdivide_obj.py). Prints one markdown
# row: mesh, vertices, k, precision, measured MiB, reserved MiB, reserved vs measured, seconds.
set -euo pipefail
cd "$(dirname "$0")/.."
mesh=$1 k=$2 precision=${3:-float64} subdivisions=${4:-0}
lapmesh=${LAPMESH_BINARY:-build/cli/lapmesh}  # another build: LAPMESH_BINARY=PATH
[ -x "$lapmesh" ] || { echo "build lapmesh first (scripts/setup.sh)" >&2; exit 2; }
work=$(mktemp -d /tmp/lapmesh-job-memory-XXXXXX)
server=
cleanup() { [ -n "$server" ] && kill "$server" 2>/dev/null && wait "$server" 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
obj=$mesh
if [ "$subdivisions" -gt 0 ]; then
  "${LAPMESH_PYTHON:-/usr/bin/python3}" bench/subdivide_obj.py "$mesh" "$work/mesh.obj" "$subdivisions"
  obj=$work/mesh.obj
fi
"$lapmesh" serve --port 0 --data-dir "$work/var" --max-k 5000 --max-vertices 10000000 \
  --max-upload-mb 4096 --job-memory-mb 1000000 --cache-mb 100000 --web-dir web --samples-dir data \
  --vendor-dir node_modules > "$work/serve.out" 2>&1 &
server=$!
for _ in $(seq 100); do grep -q "http://" "$work/serve.out" && break; sleep 0.1; done
url=$(grep -o 'http://[0-9.:]*' "$work/serve.out" | head -1)
upload=$(curl -sf -H 'Content-Type: application/octet-stream' --data-binary @"$obj" \
  "$url/api/meshes?name=mesh.obj")
id=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["id"])' "$upload")
vertices=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["vertices"])' "$upload")
sleep 2  # the server trims freed memory at most once a second after the cache was used
kib() { awk -v key="$1:" '$1 == key { print $2 }' "/proc/$server/status"; }
before=$(kib VmRSS)
echo 5 > "/proc/$server/clear_refs"  # VmHWM := VmRSS
start=$(date +%s.%N)
job=$(curl -sf -d "{\"laplacian\": \"cotan\", \"k\": $k, \"basis_precision\": \"$precision\"}" \
  "$url/api/meshes/$id/spectra")
job_url=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["job"]["url"])' "$job")
reserved=0
while :; do
  state=$(curl -sf "$url$job_url" | python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])')
  r=$(curl -sf "$url/metrics" | awk '$1 == "lapmesh_job_memory_reserved_bytes" { printf "%.0f", $2 }')
  [ "${r:-0}" -gt "$reserved" ] && reserved=$r
  case "$state" in done) break ;; failed|cancelled) echo "job $state" >&2; exit 1 ;; esac
  sleep 0.2
done
seconds=$(python3 -c "import time; print(f'{time.time() - $start:.0f}')")
peak=$(kib VmHWM)
python3 - "$(basename "$mesh" .obj)" "$subdivisions" "$vertices" "$k" "$precision" "$before" \
  "$peak" "$reserved" "$seconds" "$(cut -d' ' -f1 /proc/loadavg)" <<'PY'
import sys
name, subdivisions, n, k, precision, before, peak, reserved, seconds, load = sys.argv[1:]
measured = (int(peak) - int(before)) / 1024  # MiB
reserved_mib = int(reserved) / 2**20
label = name + (f" subdivided {subdivisions}x" if subdivisions != "0" else "")
print(f"| {label} | {int(n):,} | {k} | {precision} | {measured:,.0f} | {reserved_mib:,.0f} | "
      f"{100 * (reserved_mib / measured - 1):+.1f} % | {seconds} s | {load} |")
PY
