#include "lapmesh/normals.h"

#include <cmath>

namespace lapmesh {

// Plain loops over the columns (the positions and sums are column-major, so Eigen's row
// expressions gather three strided values per corner): the same products and sums in the same
// order as (b - a).cross(c - a) added row by row, so the same bits.
Eigen::MatrixX3d vertex_normals(const Eigen::MatrixX3d& positions,
                                const Eigen::MatrixX3i& triangles) {
  const Eigen::Index n = positions.rows();
  Eigen::MatrixX3d sums = Eigen::MatrixX3d::Zero(n, 3);
  const double* px = positions.col(0).data();
  const double* py = positions.col(1).data();
  const double* pz = positions.col(2).data();
  double* sx = sums.col(0).data();
  double* sy = sums.col(1).data();
  double* sz = sums.col(2).data();
  const int* t0 = triangles.col(0).data();
  const int* t1 = triangles.col(1).data();
  const int* t2 = triangles.col(2).data();
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const int a = t0[f], b = t1[f], c = t2[f];
    const double ux = px[b] - px[a], uy = py[b] - py[a], uz = pz[b] - pz[a];
    const double wx = px[c] - px[a], wy = py[c] - py[a], wz = pz[c] - pz[a];
    const double x = uy * wz - uz * wy, y = uz * wx - ux * wz, z = ux * wy - uy * wx;
    for (const int v : {a, b, c}) {
      sx[v] += x;
      sy[v] += y;
      sz[v] += z;
    }
  }
  for (Eigen::Index v = 0; v < n; ++v) {
    // x² + (y² + z²): the order of Eigen's unrolled sum of three.
    const double length = std::sqrt(sx[v] * sx[v] + (sy[v] * sy[v] + sz[v] * sz[v]));
    const double x = sx[v] / length, y = sy[v] / length, z = sz[v] / length;
    if (length > 0.0 && std::isfinite(length) && std::isfinite(x) && std::isfinite(y) &&
        std::isfinite(z)) {
      sx[v] = x;
      sy[v] = y;
      sz[v] = z;
    } else {
      sx[v] = 0.0;
      sy[v] = 0.0;
      sz[v] = 1.0;
    }
  }
  return sums;
}

}  // namespace lapmesh
