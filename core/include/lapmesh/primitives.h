#pragma once
// Generated meshes with known answers, for tests and benchmarks.
#include "lapmesh/mesh.h"

namespace lapmesh {

// Unit icosphere: an icosahedron subdivided `subdivisions` times (each triangle into four),
// vertices projected to the unit sphere. 10 * 4^s + 2 vertices, 20 * 4^s faces.
Mesh icosphere(int subdivisions);

// A planar grid of (nx + 1) x (ny + 1) vertices over [0, 1]^2 at z = 0, each cell split into two
// triangles along alternating diagonals; interior vertices moved by up to `jitter` of a cell
// (deterministic for a given seed) so that tests are not fooled by a regular pattern.
Mesh planar_grid(int nx, int ny, double jitter = 0.0, unsigned seed = 1);

// Loop-style midpoint subdivision without smoothing: every triangle into four, new vertices at
// edge midpoints. Used to make large meshes from real ones.
Mesh subdivide_midpoint(const Mesh& mesh);

// The mesh as a flat-shaded export writes it: every triangle its own three vertices, in face
// order (vertex 3f + k is corner k of face f). Welding on read undoes it.
Mesh split_corners(const Mesh& mesh);

}  // namespace lapmesh
