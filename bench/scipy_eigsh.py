#!/usr/bin/python3
"""SciPy's shift-invert eigsh on matrices exported by `lapmesh operators`, for comparison with
`lapmesh spectrum`: same L and M, same shift rule (sigma = -2 pi / sum(M)), same tolerance.

usage: scipy_eigsh.py DIR K [--tol 1e-8]   (DIR holds laplacian.mtx and mass.mtx)
Prints one JSON object: eigenvalues, seconds (factorization = splu of L - sigma M alone,
eigsh = the whole eigsh call, which factorises again), peak_memory_mb.
"""
import argparse
import json
import math
import resource
import time

import numpy as np
import scipy.io
import scipy.sparse
import scipy.sparse.linalg


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("dir")
    parser.add_argument("k", type=int)
    parser.add_argument("--tol", type=float, default=1e-8)
    args = parser.parse_args()
    L = scipy.sparse.csc_matrix(scipy.io.mmread(f"{args.dir}/laplacian.mtx"))
    M = scipy.sparse.csc_matrix(scipy.io.mmread(f"{args.dir}/mass.mtx"))
    sigma = -2.0 * math.pi / M.diagonal().sum()

    start = time.perf_counter()
    scipy.sparse.linalg.splu(scipy.sparse.csc_matrix(L - sigma * M))
    factorization = time.perf_counter() - start

    start = time.perf_counter()
    values = scipy.sparse.linalg.eigsh(L, k=args.k, M=M, sigma=sigma, which="LM", tol=args.tol,
                                       return_eigenvectors=True)[0]
    total = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps({"eigenvalues": np.sort(values).tolist(),
                      "seconds": {"factorization": factorization, "eigsh": total},
                      "peak_memory_mb": peak}))


if __name__ == "__main__":
    main()
