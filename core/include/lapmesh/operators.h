#pragma once
// A Laplacian and its lumped mass together, as the spectrum, the filters and the front ends use
// them. The robust Laplacian's L and M come from one intrinsic triangulation, built once here.
#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"

namespace lapmesh {

struct LaplaceOperators {
  Eigen::SparseMatrix<double> laplacian;  // n x n, L = D - W
  Eigen::VectorXd mass;                   // n, the diagonal of M
  int flips = 0;                          // robust only: the intrinsic Delaunay flips
};

// graph: L = D - A and M = I (mass_kind ignored); cotan: cotan_laplacian and vertex_areas of
// mass_kind; robust: robust_laplacian's L and its intrinsic barycentric mass for either
// mass_kind ("voronoi" names the same areas there: the robust Laplacian has one mass, the
// barycentric mass of its intrinsic triangulation, which is what its L is consistent with).
// Inputs: positions (n x 3), triangles (m x 3). Output: L and the n masses.
LaplaceOperators laplace_operators(LaplacianKind kind, MassKind mass_kind,
                                   const Eigen::MatrixX3d& positions,
                                   const Eigen::MatrixX3i& triangles);

// The mass kind a Laplacian really uses: the robust Laplacian has only its barycentric mass (so
// a requested voronoi is barycentric there); the others use what is asked (graph ignores it).
// Front ends label answers and cache entries with it, so that both names find the same result.
MassKind mass_kind_used(LaplacianKind kind, MassKind requested);

// The masses as an n x n diagonal sparse matrix.
Eigen::SparseMatrix<double> diagonal_matrix(const Eigen::VectorXd& diagonal);

}  // namespace lapmesh
