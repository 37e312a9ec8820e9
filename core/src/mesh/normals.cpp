#include "lapmesh/normals.h"

#include <Eigen/Geometry>
#include <cmath>

namespace lapmesh {

Eigen::MatrixX3d vertex_normals(const Eigen::MatrixX3d& positions,
                                const Eigen::MatrixX3i& triangles) {
  Eigen::MatrixX3d sums = Eigen::MatrixX3d::Zero(positions.rows(), 3);
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const Eigen::Vector3d a = positions.row(triangles(f, 0));
    const Eigen::Vector3d b = positions.row(triangles(f, 1));
    const Eigen::Vector3d c = positions.row(triangles(f, 2));
    const Eigen::RowVector3d weighted = (b - a).cross(c - a).transpose();
    for (int k = 0; k < 3; ++k) sums.row(triangles(f, k)) += weighted;
  }
  for (Eigen::Index v = 0; v < sums.rows(); ++v) {
    const double length = sums.row(v).norm();
    if (length > 0.0 && std::isfinite(length) && (sums.row(v) / length).allFinite())
      sums.row(v) /= length;
    else
      sums.row(v) << 0.0, 0.0, 1.0;
  }
  return sums;
}

}  // namespace lapmesh
