#!/usr/bin/env bash
# Sets up lapmesh and runs it on the bundled sample mesh (data/spot.obj, or the mesh given).
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh
mesh=${1:-data/spot.obj}
build/server/lapmesh info "$mesh"
build/server/lapmesh operators "$mesh" --laplacian cotan --mass voronoi --out out/operators
