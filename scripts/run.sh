#!/usr/bin/env bash
# Sets up lapmesh, prints the report of the bundled sample mesh (data/spot.obj, or the mesh given),
# and starts the HTTP service with that mesh uploaded and its spectrum computing.
#   LAPMESH_HOST (127.0.0.1), LAPMESH_PORT (8080), LAPMESH_DATA_DIR (var), LAPMESH_K (100)
# Ctrl-C stops the server; uploads and computed spectra stay in the data dir.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh
mesh=${1:-data/spot.obj}
host=${LAPMESH_HOST:-127.0.0.1}
port=${LAPMESH_PORT:-8080}
k=${LAPMESH_K:-100}
build/cli/lapmesh info "$mesh"

build/cli/lapmesh serve --host "$host" --port "$port" --data-dir "${LAPMESH_DATA_DIR:-var}" \
  --preload "$mesh" &
server=$!
trap 'kill "$server" 2>/dev/null || true' INT TERM
url="http://$host:$port"
for _ in $(seq 100); do
  curl -fs "$url/api/health" >/dev/null 2>&1 && break
  kill -0 "$server" 2>/dev/null || { wait "$server"; exit $?; }
  sleep 0.1
done
# Uploading the same bytes again answers with the stored mesh's id.
id=$(curl -fs --data-binary "@$mesh" "$url/api/meshes" | sed -n 's/.*"id":"\([0-9a-f]*\)".*/\1/p')
curl -fs -H 'Content-Type: application/json' -d "{\"laplacian\": \"cotan\", \"k\": $k}" \
  "$url/api/meshes/$id/spectra" >/dev/null || echo "run.sh: could not start the spectrum job" >&2
echo
echo "lapmesh is serving $mesh at $url/"
echo "  page:      $url/#mesh=$id (open it in a browser)"
echo "  mesh:      $url/api/meshes/$id"
echo "  spectrum:  $url/api/meshes/$id/spectra/cotan (computing, k = $k)"
echo "  API:       $url/api/openapi.yaml"
echo "Ctrl-C to stop."
wait "$server"
