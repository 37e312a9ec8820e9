#!/usr/bin/env python3
"""Sends every mesh of a folder to a lapmesh server and writes what it computed.

    python3 python/examples/batch.py URL FOLDER OUT [--k 30] [--lowpass 10] [--token TOKEN]

For each mesh file in FOLDER (sorted by name): upload, the k smallest eigenpairs of the cotangent
Laplacian (a progress bar on a terminal), a low-pass filter keeping the first --lowpass
frequencies; writes OUT/<name>.json (the mesh report and the eigenvalues) and
OUT/<name>.lowpass.npy (the filtered positions, n x 3 float32, in the cleaned vertex order).
Needs only the lapmesh package's client and NumPy, not the compiled module.
"""
import argparse
import json
import os
import sys
import time

import numpy as np

import lapmesh

MESH_EXTENSIONS = (".obj", ".off", ".ply", ".stl", ".gltf", ".glb", ".drc")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("url")
    parser.add_argument("folder")
    parser.add_argument("out")
    parser.add_argument("--k", type=int, default=30, help="eigenpairs per mesh (default 30)")
    parser.add_argument("--lowpass", type=int, default=10,
                        help="frequencies the low-pass filter keeps (default 10)")
    parser.add_argument("--token", default=os.environ.get("LAPMESH_TOKEN"))
    args = parser.parse_args()

    names = sorted(n for n in os.listdir(args.folder) if n.lower().endswith(MESH_EXTENSIONS))
    os.makedirs(args.out, exist_ok=True)
    client = lapmesh.Client(args.url, token=args.token)
    failed = 0
    for number, name in enumerate(names, 1):
        start = time.monotonic()
        stem = os.path.splitext(name)[0]
        try:
            mesh = client.upload(os.path.join(args.folder, name))
            spectrum = mesh.spectrum(k=args.k, progress=True)
            positions = mesh.filter("lowpass", k=args.lowpass)
        except lapmesh.ApiError as error:
            failed += 1
            print(f"[{number}/{len(names)}] {name}: {error}", file=sys.stderr)
            continue
        with open(os.path.join(args.out, f"{stem}.json"), "w") as out:
            json.dump({"mesh": mesh.report, "eigenvalues": spectrum["eigenvalues"]}, out)
        np.save(os.path.join(args.out, f"{stem}.lowpass.npy"), positions)
        print(f"[{number}/{len(names)}] {name}: {mesh.vertices} vertices, "
              f"lambda_1 = {spectrum['eigenvalues'][1]:.6g}, {time.monotonic() - start:.1f} s")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
