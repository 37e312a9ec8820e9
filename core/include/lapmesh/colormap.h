#pragma once
// Colours for signed scalar fields on a mesh, eigenvectors above all: a diverging blue-white-red
// map symmetric about 0, so the sign pattern (the nodal domains) reads at a glance and negating
// the field swaps red and blue exactly.
#include <Eigen/Core>

#include "lapmesh/spectrum.h"

namespace lapmesh {

struct ScalarColors {
  Eigen::MatrixX3d colors;  // n x 3 linear RGB in [0, 1]
  double min_value = 0.0;   // smallest value of the field
  double max_value = 0.0;   // largest value of the field
  double scale = 0.0;       // max |value|: the values drawn fully red (+scale) and blue (-scale)
};

// The map itself: s in [-1, 1] (clamped) to linear RGB. -1 is blue (0.1, 0.1, 0.8), 0 white,
// +1 red (0.8, 0.1, 0.1), linear in between; diverging_color(-s) is diverging_color(s) with red
// and blue swapped.
Eigen::Vector3d diverging_color(double s);

// Colours of a field scaled by its largest magnitude (a zero field is all white).
// Input: values (n, finite). Output: colours and the value range.
ScalarColors diverging_colors(const Eigen::VectorXd& values);

// diverging_colors of eigenvector phi_index. Throws ParameterError unless 0 <= index < k.
ScalarColors eigenvector_colors(const Eigenbasis& basis, int index);

}  // namespace lapmesh
