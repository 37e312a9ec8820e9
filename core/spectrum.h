#pragma once
// The low-frequency eigenbasis ("manifold harmonics") of a mesh Laplacian:
// the k smallest eigenpairs of L phi = lambda M phi with a lumped (diagonal) M.
// (Contract written ahead of the implementation: see issue 3.)
#include <atomic>
#include <functional>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "core/laplacian.h"
#include "core/mass.h"

namespace lapmesh {

struct Eigenbasis {
  LaplacianKind laplacian = LaplacianKind::cotan;
  MassKind mass_kind = MassKind::voronoi;  // meaningless for the graph Laplacian (M = I)
  Eigen::VectorXd eigenvalues;             // k, ascending
  Eigen::MatrixXd vectors;                 // n x k; columns M-orthonormal: Phi^T M Phi = I
  Eigen::VectorXd mass;                    // n, the diagonal of M (all ones for graph)

  int vertex_count() const { return static_cast<int>(vectors.rows()); }
  int size() const { return static_cast<int>(eigenvalues.size()); }
};

}  // namespace lapmesh
