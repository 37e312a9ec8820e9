#!/usr/bin/env bash
# HTTP service benchmark (not a test): server-side latency of filter and edit answers on a cached
# 100k-class eigenbasis, and wrk throughput of filter requests on a 10k-vertex mesh.
# Latency is the server's own Server-Timing header (parse, compute, encode; no network).
#   bench/bench_server.sh            (needs build/ and the test meshes in tests/data; takes a few minutes)
#   LAPMESH_BENCH_K=200 LAPMESH_BENCH_REPEATS=30 LAPMESH_BENCH_WRK_SECONDS=10
set -euo pipefail
cd "$(dirname "$0")/.."
bin=build/cli/lapmesh
test_data=$(cd "$(dirname "$0")/.." && pwd)/tests/data
k=${LAPMESH_BENCH_K:-200}
repeats=${LAPMESH_BENCH_REPEATS:-30}
wrk_seconds=${LAPMESH_BENCH_WRK_SECONDS:-10}
work=$(mktemp -d)
server=
cleanup() {
  [ -n "$server" ] && kill "$server" 2>/dev/null && wait "$server" 2>/dev/null
  rm -rf "$work"
}
trap cleanup EXIT

# The 100k-class mesh: the Stanford bunny with each triangle split in four at its edge midpoints.
python3 - "$test_data/meshes/stanford-bunny.obj" "$work/bunny-subdivided.obj" <<'PY'
import sys
vertices, faces = [], []
for line in open(sys.argv[1]):
    parts = line.split()
    if parts and parts[0] == 'v': vertices.append(tuple(map(float, parts[1:4])))
    elif parts and parts[0] == 'f': faces.append([int(p.split('/')[0]) - 1 for p in parts[1:4]])
midpoint = {}
def mid(a, b):
    key = (min(a, b), max(a, b))
    if key not in midpoint:
        midpoint[key] = len(vertices)
        vertices.append(tuple((x + y) / 2 for x, y in zip(vertices[a], vertices[b])))
    return midpoint[key]
out = []
for a, b, c in faces:
    ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
    out += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
with open(sys.argv[2], 'w') as f:
    f.writelines('v %.9g %.9g %.9g\n' % v for v in vertices)
    f.writelines('f %d %d %d\n' % (a + 1, b + 1, c + 1) for a, b, c in out)
PY

"$bin" serve --port 0 --data-dir "$work/var" --cache-mb 8192 --max-k 500 > "$work/server.out" 2>&1 &
server=$!
for _ in $(seq 100); do grep -q listening "$work/server.out" 2>/dev/null && break; sleep 0.1; done
url=$(sed -n 's/.*listening on \(http:[^ ]*\)\/$/\1/p' "$work/server.out")

upload() { curl -fs --data-binary "@$1" "$url/api/meshes" | sed -n 's/.*"id":"\([0-9a-f]*\)".*/\1/p'; }
spectrum() {  # mesh id, k: starts the job and waits for it
  curl -fs -H 'Content-Type: application/json' -d "{\"k\": $2}" "$url/api/meshes/$1/spectra" >/dev/null
  while ! curl -fs "$url/api/meshes/$1/spectra/cotan" > "$work/spectrum.json"; do sleep 1; done
  sed -n 's/.*"computed_seconds":\([0-9.e+-]*\).*/\1/p' "$work/spectrum.json"
}
# Median and 90th percentile of the server-side time of `repeats` identical requests.
timed() {  # label, path, body, accept
  : > "$work/times"
  for _ in $(seq "$repeats"); do
    curl -fs -o /dev/null -D - -H "Accept: $4" -H 'Content-Type: application/json' -d "$3" "$url$2" |
      sed -n 's/^Server-Timing: handler;dur=\([0-9.]*\).*/\1/p' >> "$work/times"
  done
  sort -n "$work/times" | awk -v label="$1" '{ t[NR] = $1 } END {
    printf "  %-44s median %7.1f ms   p90 %7.1f ms   (%d requests)\n", label, t[int((NR + 1) / 2)], t[int(NR * 0.9 + 0.5)], NR }'
}

big=$(upload "$work/bunny-subdivided.obj")
vertices=$(curl -fs "$url/api/meshes/$big" | sed -n 's/.*"vertices":\([0-9]*\).*/\1/p')
echo "mesh: subdivided stanford-bunny, $vertices vertices; eigenbasis k = $k"
echo "  eigensolve job: $(spectrum "$big" "$k") s"
glb=model/gltf-binary
timed "lowpass k=50, GLB" "/api/meshes/$big/filter" '{"type":"lowpass","k":50}' $glb
timed "bandreject [3,4], GLB" "/api/meshes/$big/filter" '{"type":"bandreject","frequencies":[3,4]}' $glb
timed "lowpass k=50, Draco GLB (14 bits)" "/api/meshes/$big/filter?draco=1" '{"type":"lowpass","k":50}' $glb
timed "bandreject [3,4], Draco GLB (14 bits)" "/api/meshes/$big/filter?draco=1" '{"type":"bandreject","frequencies":[3,4]}' $glb
timed "lowpass k=50, float32" "/api/meshes/$big/filter" '{"type":"lowpass","k":50}' application/octet-stream
edit='{"method":"laplacian","roi":{"center":0,"radius":0.02},"handles":[{"vertex":0,"position":[0,0.2,0]}]}'
curl -fs -o /dev/null -d "$edit" "$url/api/meshes/$big/edit"  # factorises once
timed "edit, cached factorisation, GLB" "/api/meshes/$big/edit" "$edit" $glb
timed "edit, cached factorisation, float32" "/api/meshes/$big/edit" "$edit" application/octet-stream

small=$(upload "$test_data/meshes/spot.obj")
echo "mesh: spot, 11533 vertices; eigenbasis k = $k ($(spectrum "$small" "$k") s)"
cat > "$work/lowpass.lua" <<'LUA'
wrk.method = "POST"
wrk.body = '{"type":"lowpass","k":50}'
wrk.headers["Content-Type"] = "application/json"
wrk.headers["Accept"] = "model/gltf-binary"
LUA
echo "  wrk: POST lowpass k=50 (GLB), 2 threads, 8 connections, ${wrk_seconds} s"
wrk -t2 -c8 -d"${wrk_seconds}s" -s "$work/lowpass.lua" "$url/api/meshes/$small/filter" |
  grep -E "Requests/sec|Non-2xx|Socket errors|Latency" | sed 's/^/    /'
