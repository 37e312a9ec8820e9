#!/usr/bin/env bash
# The working memory of one spectrum job in `lapmesh serve` against what the server reserves for
# it (spectrum_job_bytes, server/service.h; docs/http-api.md#memory): the process's peak resident
# memory during the job (VmHWM, reset just before it through /proc/PID/clear_refs) over its
# resident memory before it (mesh uploaded and cached, nothing else), and the reservation read
# from /metrics while the job runs. Memory is not affected by the machine's load; time is.
#
#   bench/job_memory.sh MESH.obj K [float64|float32] [SUBDIVISIONS] [FIRST_PAIRS]
#
# SUBDIVISIONS midpoint-subdivides the mesh first (bench/subdivide_obj.py). Prints one markdown
# row: mesh, vertices, k, precision, measured MiB, reserved MiB, reserved vs measured, seconds,
# seconds until FIRST_PAIRS (default 50, at most K) pairs are served, load. The job is polled as
# the page polls it (web/js/spectrum-panel.js): its record every 0.2 s and, when its `pairs`
# grew, the (partial) spectrum; the pairs count as served when that answer has them.
set -euo pipefail
cd "$(dirname "$0")/.."
mesh=$1 k=$2 precision=${3:-float64} subdivisions=${4:-0} first_pairs=${5:-50}
[ "$first_pairs" -gt "$k" ] && first_pairs=$k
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
# One process posts the job and polls it (a shell loop spawning curl and python per poll missed
# jobs of a second and added its own start-up to the first pairs' time): prints the largest
# reservation seen in /metrics, the job's seconds and those until the first pairs were served.
read -r reserved seconds first_seconds < <(python3 - "$url" "$id" "$k" "$precision" "$first_pairs" <<'PY'
import json, sys, time, urllib.request
url, mesh_id, k, precision, first_pairs = sys.argv[1:]
get = lambda path: urllib.request.urlopen(url + path).read()
start = time.time()
body = json.dumps({"laplacian": "cotan", "k": int(k), "basis_precision": precision}).encode()
job = json.loads(urllib.request.urlopen(url + f"/api/meshes/{mesh_id}/spectra", body).read())["job"]
reserved, first, pairs_seen = 0, None, 0
while True:
    record = json.loads(get(job["url"]))
    for line in get("/metrics").decode().splitlines():
        if line.startswith("lapmesh_job_memory_reserved_bytes "):
            reserved = max(reserved, int(float(line.split()[1])))
    state, pairs = record["state"], record.get("pairs") or 0
    if first is None and (pairs > pairs_seen or state == "done"):  # as the page asks for them
        pairs_seen = pairs
        served = json.loads(get(f"/api/meshes/{mesh_id}/spectra/cotan?basis_precision={precision}"))
        if served["k"] >= int(first_pairs):
            first = time.time() - start
    if state == "done":
        break
    if state in ("failed", "cancelled"):
        sys.exit(f"job {state}: {record.get('message')}")
    time.sleep(0.2)
print(reserved, f"{time.time() - start:.0f}", "" if first is None else f"{first:.2f}")
PY
)
peak=$(kib VmHWM)
python3 - "$(basename "$mesh" .obj)" "$subdivisions" "$vertices" "$k" "$precision" "$before" \
  "$peak" "$reserved" "$seconds" "$first_seconds" "$(cut -d' ' -f1 /proc/loadavg)" <<'PY'
import sys
name, subdivisions, n, k, precision, before, peak, reserved, seconds, first, load = sys.argv[1:]
measured = (int(peak) - int(before)) / 1024  # MiB
reserved_mib = int(reserved) / 2**20
label = name + (f" subdivided {subdivisions}x" if subdivisions != "0" else "")
print(f"| {label} | {int(n):,} | {k} | {precision} | {measured:,.0f} | {reserved_mib:,.0f} | "
      f"{100 * (reserved_mib / measured - 1):+.1f} % | {seconds} s | {first + ' s' if first else '–'} | {load} |")
PY
