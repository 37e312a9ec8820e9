#include "lapmesh/operators.h"

#include "lapmesh/robust_laplacian.h"

namespace lapmesh {

LaplaceOperators laplace_operators(LaplacianKind kind, MassKind mass_kind,
                                   const Eigen::MatrixX3d& positions,
                                   const Eigen::MatrixX3i& triangles) {
  LaplaceOperators ops;
  switch (kind) {
    case LaplacianKind::graph:
      ops.laplacian = graph_laplacian(triangles, static_cast<int>(positions.rows()));
      ops.mass = Eigen::VectorXd::Ones(positions.rows());
      break;
    case LaplacianKind::cotan:
      ops.laplacian = cotan_laplacian(positions, triangles);
      ops.mass = vertex_areas(mass_kind, positions, triangles);
      break;
    case LaplacianKind::robust: {
      RobustLaplacian robust = robust_laplacian(positions, triangles);
      ops.laplacian = std::move(robust.laplacian);
      ops.mass = std::move(robust.mass);
      ops.flips = robust.flips;
      break;
    }
  }
  return ops;
}

MassKind mass_kind_used(LaplacianKind kind, MassKind requested) {
  return kind == LaplacianKind::robust ? MassKind::barycentric : requested;
}

Eigen::SparseMatrix<double> diagonal_matrix(const Eigen::VectorXd& diagonal) {
  const int n = static_cast<int>(diagonal.size());
  Eigen::SparseMatrix<double> M(n, n);
  M.resizeNonZeros(n);
  for (int v = 0; v < n; ++v) {
    M.outerIndexPtr()[v] = v;
    M.innerIndexPtr()[v] = v;
    M.valuePtr()[v] = diagonal[v];
  }
  M.outerIndexPtr()[n] = n;
  return M;
}

}  // namespace lapmesh
