#!/usr/bin/env bash
# Installs the build tree BUILD into a temporary prefix and imports the installed package with
# PYTHON from PREFIX/INSTALL_DIR (docs/python.md, "Installation"), outside the source tree.
set -euo pipefail
build=$1 python=$2 install_dir=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
cd "$work"
PYTHONPATH="$work/prefix/$install_dir" PYTHONDONTWRITEBYTECODE=1 "$python" - "$work/prefix" <<'PY'
import sys
import numpy as np
import lapmesh

assert lapmesh.__file__.startswith(sys.argv[1]), lapmesh.__file__
assert lapmesh.__version__ != "unknown"
# A regular tetrahedron: 4 vertices, the dense solve; the graph Laplacian of K4 has eigenvalues
# 0, 4, 4, 4, and k = 3 cuts that cluster, which is returned whole.
V = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)
F = np.array([[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]])
values, vectors = lapmesh.eigs(V, F, k=3, laplacian="graph")
assert np.allclose(values, [0, 4, 4, 4]), values
print("installed lapmesh", lapmesh.__version__, "in", lapmesh.__file__)
PY
