#!/usr/bin/python3
"""The lowest eigenvalues of L phi = lambda M phi by a dense generalised eigensolver (SciPy's
scipy.linalg.eigh, LAPACK), from the reference .mtx matrices here, which were computed outside
lapmesh. Produces hand_lowres.cotan.voronoi.eigenvalues.json:

    /usr/bin/python3 tests/data/reference/dense_eigenvalues.py hand_lowres cotan voronoi 420
"""
import json
import sys

import numpy as np
import scipy
import scipy.io
import scipy.linalg


def main():
    mesh, laplacian, mass, count = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    L = scipy.io.mmread(f"{mesh}.{laplacian}.laplacian.mtx").toarray()
    M = scipy.io.mmread(f"{mesh}.{mass}.mass.mtx").toarray()
    values = scipy.linalg.eigh(L, M, eigvals_only=True)[:count]
    out = {"mesh": f"{mesh}.obj", "laplacian": laplacian, "mass": mass,
           "method": "scipy.linalg.eigh(L, M) dense, all eigenvalues, the lowest kept",
           "scipy": scipy.__version__, "numpy": np.__version__,
           "eigenvalues": [float(v) for v in values]}
    with open(f"{mesh}.{laplacian}.{mass}.eigenvalues.json", "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
