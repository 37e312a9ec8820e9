#include "lapmesh/laplacian.h"

#include <algorithm>
#include <vector>

#include "lapmesh/error.h"
#include "lapmesh/robust_laplacian.h"
#include "operators/laplacian_assembly.h"

namespace lapmesh {
LaplacianKind parse_laplacian_kind(std::string_view name) {
  if (name == "graph") return LaplacianKind::graph;
  if (name == "cotan") return LaplacianKind::cotan;
  if (name == "robust") return LaplacianKind::robust;
  throw ParameterError("unknown Laplacian '" + std::string(name) +
                       "' (expected graph, cotan or robust)");
}

const char* to_string(LaplacianKind kind) {
  switch (kind) {
    case LaplacianKind::graph:
      return "graph";
    case LaplacianKind::cotan:
      return "cotan";
    case LaplacianKind::robust:
      return "robust";
  }
  return "cotan";
}

bool is_degenerate_triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                            const Eigen::Vector3d& c) {
  const Eigen::Vector3d p[3] = {a, b, c};
  return detail::is_degenerate_face(p, (b - a).cross(c - a).norm());
}

Eigen::SparseMatrix<double> graph_laplacian(const Eigen::MatrixX3i& triangles, int vertex_count) {
  return detail::assemble_laplacian(
      triangles, vertex_count, [](Eigen::Index, int) { return 1.0; }, true);
}

namespace detail {

Eigen::MatrixX3d half_cotangents(const Eigen::MatrixX3d& positions,
                                 const Eigen::MatrixX3i& triangles) {
  const Eigen::Index m = triangles.rows();
  Eigen::MatrixX3d half_cot(m, 3);
  advise_huge_pages(half_cot.data(), sizeof(double) * 3 * m);
#pragma omp parallel for schedule(static, 8192)
  for (Eigen::Index f = 0; f < m; ++f) {
    const Eigen::Vector3d p[3] = {positions.row(triangles(f, 0)), positions.row(triangles(f, 1)),
                                  positions.row(triangles(f, 2))};
    if (is_degenerate_triangle(p[0], p[1], p[2])) {
      half_cot.row(f).setZero();
      continue;
    }
    double face[3];
    face_half_cotangents(p, (p[1] - p[0]).cross(p[2] - p[0]).norm(), face);
    for (int k = 0; k < 3; ++k) half_cot(f, k) = face[k];
  }
  return half_cot;
}

}  // namespace detail

Eigen::SparseMatrix<double> cotan_laplacian(const Eigen::MatrixX3d& positions,
                                            const Eigen::MatrixX3i& triangles) {
  const Eigen::MatrixX3d half_cot = detail::half_cotangents(positions, triangles);
  return detail::assemble_laplacian(
      triangles, static_cast<int>(positions.rows()),
      [&](Eigen::Index f, int k) { return half_cot(f, k); }, false);
}

Eigen::SparseMatrix<double> laplacian(LaplacianKind kind, const Eigen::MatrixX3d& positions,
                                      const Eigen::MatrixX3i& triangles) {
  if (kind == LaplacianKind::graph)
    return graph_laplacian(triangles, static_cast<int>(positions.rows()));
  if (kind == LaplacianKind::robust) return robust_laplacian(positions, triangles).laplacian;
  return cotan_laplacian(positions, triangles);
}

}  // namespace lapmesh
