// The in-place sort the block eigensolver applies to its locked pairs
// (core/src/spectrum/permutation.h): against a plain gather into fresh memory, on permutations of
// every cycle structure.
#include <algorithm>
#include <numeric>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Core>

#include "spectrum/permutation.h"

namespace lapmesh {
namespace {

using Eigen::Index;

// Column j is filled with values that tell it apart from every other column.
Eigen::MatrixXd labelled_columns(Index rows, Index cols) {
  Eigen::MatrixXd columns(rows, cols);
  for (Index j = 0; j < cols; ++j)
    for (Index i = 0; i < rows; ++i)
      columns(i, j) = 1000.0 * static_cast<double>(j) + static_cast<double>(i);
  return columns;
}

// The reference: values[j] <- values[order[j]], columns likewise, into new storage.
void expect_gather(const std::vector<Index>& order, const char* what) {
  const Index count = static_cast<Index>(order.size());
  Eigen::VectorXd values =
      Eigen::VectorXd::LinSpaced(count, 0.5, 0.5 + static_cast<double>(count) - 1);
  Eigen::MatrixXd columns = labelled_columns(5, count);
  Eigen::VectorXd expected_values(count);
  Eigen::MatrixXd expected_columns(5, count);
  for (Index j = 0; j < count; ++j) {
    expected_values[j] = values[order[static_cast<size_t>(j)]];
    expected_columns.col(j) = columns.col(order[static_cast<size_t>(j)]);
  }
  permute_in_place(order, values, columns);
  EXPECT_EQ(values, expected_values) << what;
  EXPECT_EQ(columns, expected_columns) << what;
}

TEST(Permutation, InPlaceEqualsAGatherForEveryCycleStructure) {
  expect_gather({}, "empty");
  expect_gather({0}, "one");
  expect_gather({0, 1, 2, 3}, "identity");
  expect_gather({1, 0, 3, 2}, "two swaps");
  expect_gather({1, 2, 3, 4, 0}, "one 5-cycle");  // a scatter instead of a gather fails here
  expect_gather({4, 3, 2, 1, 0}, "reversal");
  expect_gather({2, 0, 1, 3, 5, 4, 6}, "a 3-cycle, a swap and fixed points");
  std::mt19937 random(3);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<Index> order(static_cast<size_t>(1 + trial * 3));
    std::iota(order.begin(), order.end(), Index{0});
    std::shuffle(order.begin(), order.end(), random);
    expect_gather(order, "random");
  }
}

TEST(Permutation, AscendingOrderIsStableAndReadsOnlyTheFirstCount) {
  Eigen::VectorXd values(7);
  values << 3.0, 1.0, 2.0, 1.0, 3.0, 0.5, -9.0;  // the last entry lies past count
  const std::vector<Index> order = ascending_order(values, 6);
  EXPECT_EQ(order, (std::vector<Index>{5, 1, 3, 2, 0, 4}));  // equal values in their input order
  EXPECT_TRUE(ascending_order(values, 0).empty());
}

// As the eigensolver uses it: the first `count` columns of a wider buffer sorted by their values,
// each vector staying with its value, the columns past count untouched.
TEST(Permutation, SortsEigenpairsInPlaceInsideAWiderBuffer) {
  const Index rows = 6, count = 9, width = 12;
  std::mt19937 random(11);
  std::uniform_real_distribution<double> uniform(0.0, 10.0);
  Eigen::VectorXd values(width);
  for (Index j = 0; j < width; ++j) values[j] = uniform(random);
  Eigen::MatrixXd vectors = labelled_columns(rows, width);
  const Eigen::VectorXd original_values = values;
  const Eigen::MatrixXd original_vectors = vectors;

  permute_in_place(ascending_order(values, count), values.head(count), vectors.leftCols(count));

  EXPECT_TRUE(std::is_sorted(values.data(), values.data() + count));
  for (Index j = 0; j < count; ++j) {
    const Index source = static_cast<Index>(vectors(0, j) / 1000.0);  // the column's label
    ASSERT_LT(source, count);
    EXPECT_EQ(values[j], original_values[source]) << j;
    EXPECT_EQ(vectors.col(j), original_vectors.col(source)) << j;
  }
  EXPECT_EQ(values.tail(width - count), original_values.tail(width - count));
  EXPECT_EQ(vectors.rightCols(width - count), original_vectors.rightCols(width - count));
}

TEST(Permutation, RejectsWhatIsNotAPermutationOfTheColumns) {
  Eigen::VectorXd values = Eigen::VectorXd::Zero(3);
  Eigen::MatrixXd columns = Eigen::MatrixXd::Zero(2, 3);
  EXPECT_THROW(permute_in_place({0, 1}, values, columns), std::invalid_argument);     // too short
  EXPECT_THROW(permute_in_place({0, 1, 1}, values, columns), std::invalid_argument);  // repeated
  EXPECT_THROW(permute_in_place({0, 1, 3}, values, columns),
               std::invalid_argument);  // out of range
  EXPECT_THROW(permute_in_place({0, -1, 2}, values, columns), std::invalid_argument);  // negative
  Eigen::MatrixXd narrow = Eigen::MatrixXd::Zero(2, 2);
  EXPECT_THROW(permute_in_place({0, 1, 2}, values, narrow),
               std::invalid_argument);  // columns differ
}

}  // namespace
}  // namespace lapmesh
