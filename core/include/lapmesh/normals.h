#pragma once
// Per-vertex normals for shading and for formats that carry them (GLB).
#include <Eigen/Core>

namespace lapmesh {

// Area-weighted vertex normals: each vertex gets the normalised sum of its faces' cross products
// (twice their area times their unit normal), so large faces dominate and slivers barely count.
// A vertex with no face, or whose faces' normals cancel or are all zero-area, gets +z so the
// result is always a finite unit vector.
// Inputs: positions (n x 3), triangles (m x 3, ids < n). Output: n x 3 unit rows.
Eigen::MatrixX3d vertex_normals(const Eigen::MatrixX3d& positions,
                                const Eigen::MatrixX3i& triangles);

}  // namespace lapmesh
