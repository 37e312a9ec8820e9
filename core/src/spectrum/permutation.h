#pragma once
// Sorting eigenpairs by their values without a second copy of the eigenvectors: the order is
// found on the values alone, then applied to values and columns in place.
#include <algorithm>
#include <cstddef>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>

namespace lapmesh {

// The order that sorts values.head(count) ascending, as a gather: sorted[j] = values[order[j]].
// Stable, so equal values keep the order they came in.
inline std::vector<Eigen::Index> ascending_order(const Eigen::Ref<const Eigen::VectorXd>& values,
                                                 Eigen::Index count) {
  std::vector<Eigen::Index> order(static_cast<std::size_t>(count));
  for (Eigen::Index i = 0; i < count; ++i) order[static_cast<std::size_t>(i)] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](Eigen::Index a, Eigen::Index c) { return values[a] < values[c]; });
  return order;
}

// values[j] <- values[order[j]] and columns.col(j) <- columns.col(order[j]) for every j, in
// place: each cycle of the permutation is followed once, holding one column aside, so the
// extra memory is one column and order.size() flags however wide `columns` is. order must be a
// permutation of 0 .. values.size() - 1 (as ascending_order gives); columns has as many columns
// as values has entries. Throws std::invalid_argument otherwise: a programming error (the
// eigensolver passes ascending_order's result; no input reaches this), not a lapmesh::Error.
inline void permute_in_place(const std::vector<Eigen::Index>& order,
                             Eigen::Ref<Eigen::VectorXd> values,
                             Eigen::Ref<Eigen::MatrixXd> columns) {
  const Eigen::Index count = values.size();
  if (static_cast<Eigen::Index>(order.size()) != count || columns.cols() != count)
    throw std::invalid_argument("permute_in_place: sizes differ");
  std::vector<bool> seen(order.size(), false);
  for (const Eigen::Index source : order) {
    if (source < 0 || source >= count || seen[static_cast<std::size_t>(source)])
      throw std::invalid_argument("permute_in_place: not a permutation");
    seen[static_cast<std::size_t>(source)] = true;
  }
  std::vector<bool> placed(order.size(), false);
  Eigen::VectorXd carried(columns.rows());  // the column held aside (allocated once)
  for (Eigen::Index start = 0; start < count; ++start) {
    if (placed[static_cast<std::size_t>(start)]) continue;
    // The cycle through `start`: each target takes its source's entry, and the last target,
    // whose source is `start` again, takes the entry held aside.
    carried.head(columns.rows()) = columns.col(start);
    const double carried_value = values[start];
    Eigen::Index target = start;
    for (Eigen::Index source = order[static_cast<std::size_t>(target)]; source != start;
         target = source, source = order[static_cast<std::size_t>(target)]) {
      columns.col(target) = columns.col(source);
      values[target] = values[source];
      placed[static_cast<std::size_t>(target)] = true;
    }
    columns.col(target) = carried;
    values[target] = carried_value;
    placed[static_cast<std::size_t>(target)] = true;
  }
}

}  // namespace lapmesh
