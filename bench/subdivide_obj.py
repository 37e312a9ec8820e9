#!/usr/bin/python3
"""Midpoint subdivision of an OBJ (every triangle into four, no smoothing), as
core/include/lapmesh/primitives.h's subdivide_midpoint does, to make large benchmark meshes
from real ones.

usage: subdivide_obj.py IN.obj OUT.obj [TIMES]
"""
import sys

import numpy as np


def read_obj(path):
    vertices, faces = [], []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                vertices.append([float(x) for x in parts[1:4]])
            elif parts[0] == "f":
                ids = [int(p.split("/")[0]) - 1 for p in parts[1:]]
                for i in range(1, len(ids) - 1):
                    faces.append([ids[0], ids[i], ids[i + 1]])
    return np.array(vertices), np.array(faces, dtype=np.int64)


def subdivide(vertices, faces):
    n = len(vertices)
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges.sort(axis=1)
    unique, inverse = np.unique(edges, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    m = len(faces)
    ab, bc, ca = (n + inverse[i * m:(i + 1) * m] for i in range(3))
    a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
    new_faces = np.concatenate([np.stack(t, axis=1) for t in
                                ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    midpoints = 0.5 * (vertices[unique[:, 0]] + vertices[unique[:, 1]])
    return np.concatenate([vertices, midpoints]), new_faces


def main():
    vertices, faces = read_obj(sys.argv[1])
    for _ in range(int(sys.argv[3]) if len(sys.argv) > 3 else 1):
        vertices, faces = subdivide(vertices, faces)
    with open(sys.argv[2], "w") as out:
        out.write("".join("v %.17g %.17g %.17g\n" % tuple(v) for v in vertices))
        out.write("".join("f %d %d %d\n" % tuple(f + 1) for f in faces))


if __name__ == "__main__":
    main()
