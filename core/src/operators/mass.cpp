#include "lapmesh/mass.h"

#include "lapmesh/error.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/operators.h"
#include "platform/memory.h"

namespace lapmesh {

MassKind parse_mass_kind(std::string_view name) {
  if (name == "voronoi") return MassKind::voronoi;
  if (name == "barycentric") return MassKind::barycentric;
  throw ParameterError("unknown mass '" + std::string(name) +
                       "' (expected voronoi or barycentric)");
}

const char* to_string(MassKind kind) {
  return kind == MassKind::voronoi ? "voronoi" : "barycentric";
}

Eigen::VectorXd vertex_areas(MassKind kind, const Eigen::MatrixX3d& positions,
                             const Eigen::MatrixX3i& triangles) {
  Eigen::VectorXd areas = Eigen::VectorXd::Zero(positions.rows());
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const Eigen::Vector3d p[3] = {positions.row(triangles(f, 0)), positions.row(triangles(f, 1)),
                                  positions.row(triangles(f, 2))};
    if (is_degenerate_triangle(p[0], p[1], p[2])) continue;
    const double doubled_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    const double area = 0.5 * doubled_area;
    double share[3];
    if (kind == MassKind::barycentric) {
      share[0] = share[1] = share[2] = area / 3.0;
    } else {
      int obtuse = -1;
      for (int k = 0; k < 3; ++k)
        if ((p[(k + 1) % 3] - p[k]).dot(p[(k + 2) % 3] - p[k]) < 0) obtuse = k;
      if (obtuse >= 0) {
        for (int k = 0; k < 3; ++k) share[k] = k == obtuse ? area / 2.0 : area / 4.0;
      } else {
        double cot[3];
        for (int k = 0; k < 3; ++k) {
          const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], w = p[(k + 2) % 3] - p[k];
          cot[k] = u.dot(w) / doubled_area;
        }
        // Corner k's Voronoi region: the edges at k weighted by the cotangent of the far angle.
        for (int k = 0; k < 3; ++k) {
          const int j = (k + 1) % 3, l = (k + 2) % 3;
          share[k] =
              ((p[j] - p[k]).squaredNorm() * cot[l] + (p[l] - p[k]).squaredNorm() * cot[j]) / 8.0;
        }
      }
    }
    for (int k = 0; k < 3; ++k) areas[triangles(f, k)] += share[k];
  }
  return areas;
}

Eigen::SparseMatrix<double> mass_matrix(MassKind kind, const Eigen::MatrixX3d& positions,
                                        const Eigen::MatrixX3i& triangles) {
  return diagonal_matrix(vertex_areas(kind, positions, triangles));
}

double surface_area(const Eigen::MatrixX3d& positions, const Eigen::MatrixX3i& triangles) {
  // Each face's area on every thread, then one sum in face order: the same bits for any count.
  const Eigen::Index m = triangles.rows();
  ScratchVector<double> areas(static_cast<std::size_t>(m));
#pragma omp parallel for schedule(static, 8192)
  for (Eigen::Index f = 0; f < m; ++f) {
    const Eigen::Vector3d a = positions.row(triangles(f, 0)), b = positions.row(triangles(f, 1)),
                          c = positions.row(triangles(f, 2));
    areas[f] = is_degenerate_triangle(a, b, c) ? 0.0 : 0.5 * (b - a).cross(c - a).norm();
  }
  double area = 0.0;
  for (const double face : areas) area += face;
  return area;
}

}  // namespace lapmesh
