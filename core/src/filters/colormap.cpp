#include "lapmesh/colormap.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "lapmesh/error.h"

namespace lapmesh {

Eigen::Vector3d diverging_color(double s) {
  const Eigen::Vector3d white(1.0, 1.0, 1.0), red(0.8, 0.1, 0.1), blue(0.1, 0.1, 0.8);
  s = std::clamp(s, -1.0, 1.0);
  // Written as the same interpolation for both signs, so that -s gives exactly the channel swap.
  const double weight = std::abs(s);
  return (1.0 - weight) * white + weight * (s >= 0.0 ? red : blue);
}

ScalarColors diverging_colors(const Eigen::VectorXd& values) {
  if (!values.allFinite()) throw ParameterError("cannot colour a field with non-finite values");
  ScalarColors result;
  result.colors.resize(values.size(), 3);
  if (values.size() == 0) return result;
  result.min_value = values.minCoeff();
  result.max_value = values.maxCoeff();
  result.scale = std::max(-result.min_value, result.max_value);
  const double inverse = result.scale > 0.0 ? 1.0 / result.scale : 0.0;
  for (Eigen::Index v = 0; v < values.size(); ++v)
    result.colors.row(v) = diverging_color(values[v] * inverse).transpose();
  return result;
}

ScalarColors eigenvector_colors(const Eigenbasis& basis, int index) {
  const int count = basis.vector_count();
  if (index < 0 || index >= count)
    throw ParameterError("eigenvector " + std::to_string(index) +
                         " is out of range; the eigenbasis has " + std::to_string(count) +
                         " (0 to " + std::to_string(count - 1) + ")");
  return diverging_colors(basis.vector(index));
}

}  // namespace lapmesh
