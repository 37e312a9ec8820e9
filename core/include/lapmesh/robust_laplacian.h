#pragma once
// The robust Laplacian of Sharp and Crane, "A Laplacian for Nonmanifold Triangle Meshes" (SGP
// 2020): the cotangent Laplacian and lumped mass of the intrinsic Delaunay triangulation of the
// mesh's tufted cover, after intrinsic mollification of its edge lengths. It is defined on any
// triangle mesh (non-manifold edges and vertices, zero-area and needle triangles), its
// off-diagonal entries are <= the flip tolerance (1e-6 relative weight) and every vertex gets a
// positive area. It equals geometry-central's buildTuftedLaplacian(mesh, geometry, 1e-5).
#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace lapmesh {

struct RobustLaplacian {
  Eigen::SparseMatrix<double> laplacian;  // n x n, L = D - W (positive semi-definite)
  Eigen::VectorXd mass;                   // n, barycentric areas of the intrinsic triangulation
  int flips = 0;                          // edge flips the intrinsic Delaunay triangulation took
  double mollification = 0.0;             // epsilon added to every edge length (0: none needed)
};

// Steps, in order:
//  1. mollification: delta = mollify_factor x the mean edge length; every edge length grows by
//     epsilon = max(0, max over triangles and corners of l_c - l_a - l_b + delta), so every
//     triangle satisfies the triangle inequality with margin delta (and has positive area);
//  2. the tufted cover: every face twice (both orientations), the copies glued around each edge
//     in the cyclic order of the faces about that edge, so that the cover is a closed,
//     oriented, edge-manifold surface (a boundary edge glues a face's two copies);
//  3. intrinsic Delaunay flips on edge lengths: an edge is flipped while its cotan weight (half
//     the sum of its opposite cotangents) is below -1e-6 (dimensionless, any scale);
//  4. the cotangent weights and the barycentric (a third of each triangle per corner) mass of
//     that triangulation, both halved because the cover holds every face twice.
// Inputs: positions (n x 3), triangles (m x 3, ids < n, no repeated id within a face: a cleaned
//   mesh, clean.h), mollify_factor (> 0, else ParameterError: without a margin a zero-area
//   triangle would give infinite cotangents).
// Output: L (n x n, symmetric, rows sum to 0), the mass diagonal (n; 0 only for a vertex that no
//   triangle uses), the flip count and epsilon.
// Throws SolverError if the flips do not finish (a bound far above what any mesh needs).
RobustLaplacian robust_laplacian(const Eigen::MatrixX3d& positions,
                                 const Eigen::MatrixX3i& triangles, double mollify_factor = 1e-5);

}  // namespace lapmesh
