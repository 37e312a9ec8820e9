// The dense and sparse kernels under the eigensolver and the editors: the threaded sparse
// Cholesky solves and the row-split BLAS products, against plain Eigen arithmetic.
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include <signal.h>

#include <gtest/gtest.h>
#include <omp.h>

#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/primitives.h"
#include "platform/memory.h"
#include "spectrum/blas.h"
#include "spectrum/ordering.h"
#include "spectrum/sparse_cholesky.h"

namespace lapmesh {
namespace {

Eigen::MatrixXd random_matrix(Eigen::Index rows, Eigen::Index cols, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> normal;
  return Eigen::MatrixXd::NullaryExpr(rows, cols, [&]() { return normal(random); });
}

// The shifted Laplacian L + M of a 10k-vertex sphere: the eigensolver's kind of matrix.
Eigen::SparseMatrix<double> shifted_laplacian() {
  const Mesh sphere = icosphere(5);
  Eigen::SparseMatrix<double> A = cotan_laplacian(sphere.positions, sphere.triangles);
  A.diagonal() += vertex_areas(MassKind::voronoi, sphere.positions, sphere.triangles);
  return A;
}

// Every layout of the solves with every ordering.
class CholeskySolveTest
    : public ::testing::TestWithParam<std::tuple<CholeskySolves, CholeskyOrdering>> {
 protected:
  static SparseCholesky factorise(const Eigen::SparseMatrix<double>& A) {
    return SparseCholesky(A, std::get<0>(GetParam()), std::get<1>(GetParam()));
  }
};

TEST_P(CholeskySolveTest, SolvesEveryColumnCountAsSingleColumnSolvesDo) {
  const Eigen::SparseMatrix<double> A = shifted_laplacian();
  const SparseCholesky cholesky(A, std::get<0>(GetParam()), std::get<1>(GetParam()));
  for (const int columns : {1, 2, 3, 5, 8}) {
    const Eigen::MatrixXd rhs =
        random_matrix(A.rows(), columns, 10u + static_cast<unsigned>(columns));
    const Eigen::MatrixXd solved = cholesky.solve(rhs);
    const double residual = (A * solved - rhs).norm() / rhs.norm();
    EXPECT_LT(residual, 1e-10) << columns << " columns";
    // Column groups go to different threads: each column must come out as it does alone (up to
    // the rounding of CHOLMOD's multi-column kernels).
    for (int c = 0; c < columns; ++c) {
      const Eigen::MatrixXd alone = cholesky.solve(rhs.col(c));
      EXPECT_LT((solved.col(c) - alone).cwiseAbs().maxCoeff(), 1e-12 * alone.cwiseAbs().maxCoeff())
          << "column " << c << " of " << columns;
    }
  }
}

TEST_P(CholeskySolveTest, SolvesInPlaceThroughABlockOfALargerMatrix) {
  const Eigen::SparseMatrix<double> A = shifted_laplacian();
  const SparseCholesky cholesky(A, std::get<0>(GetParam()), std::get<1>(GetParam()));
  Eigen::MatrixXd storage = random_matrix(A.rows() + 7, 6, 3);
  const Eigen::MatrixXd before = storage;
  auto block = storage.block(0, 1, A.rows(), 4);  // outer stride n + 7
  const Eigen::MatrixXd rhs = block;
  cholesky.solve_in_place(block);
  EXPECT_LT((A * Eigen::MatrixXd(block) - rhs).norm() / rhs.norm(), 1e-10);
  EXPECT_EQ(storage.col(0), before.col(0));
  EXPECT_EQ(storage.col(5), before.col(5));
  EXPECT_EQ(storage.bottomRows(7).middleCols(1, 4), before.bottomRows(7).middleCols(1, 4));
}

TEST_P(CholeskySolveTest, RefusesAnIndefiniteMatrix) {
  Eigen::SparseMatrix<double> A = shifted_laplacian();
  A.coeffRef(17, 17) = -1.0;
  EXPECT_THROW(factorise(A), NotPositiveDefinite);
  EXPECT_THROW(factorise(A), SolverError);  // one error kind for every solver failure
}

TEST_P(CholeskySolveTest, RefusesARightHandSideOfTheWrongSize) {
  const SparseCholesky cholesky(shifted_laplacian(), std::get<0>(GetParam()),
                                std::get<1>(GetParam()));
  EXPECT_THROW(cholesky.solve(Eigen::MatrixXd::Ones(5, 1)), std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(
    BothLayoutsAndOrderings, CholeskySolveTest,
    ::testing::Combine(
        ::testing::Values(CholeskySolves::parallel_columns, CholeskySolves::supernodal),
        ::testing::Values(CholeskyOrdering::minimum_degree, CholeskyOrdering::nested_dissection,
                          CholeskyOrdering::split_nested_dissection)),
    [](const auto& info) {
      return std::string(std::get<0>(info.param) == CholeskySolves::supernodal
                             ? "supernodal"
                             : "parallel_columns") +
             (std::get<1>(info.param) == CholeskyOrdering::nested_dissection         ? "_metis"
              : std::get<1>(info.param) == CholeskyOrdering::split_nested_dissection ? "_split"
                                                                                     : "_amd");
    });

// The parallel solves' contract, for the kernel `cholesky` uses: each column of rhs comes out the
// same bytes however it is grouped and threaded (alone, in passes of 8, 4, 2 and 1 columns: 13 =
// 8 + 4 + 1; on one thread or two; on every run), so the eigensolver's answers do not depend on the
// thread count, and the solve agrees with `reference` (the supernodal one) to rounding: it reads
// the factor's every non-zero. Returns the solution.
Eigen::MatrixXd expect_each_column_the_same_bytes(const SparseCholesky& cholesky,
                                                  const Eigen::MatrixXd& rhs,
                                                  const Eigen::MatrixXd& reference) {
  Eigen::MatrixXd one_thread = rhs, two_threads = rhs;
  cholesky.solve_in_place(one_thread, 1);
  cholesky.solve_in_place(two_threads, 2);
  EXPECT_TRUE(one_thread == two_threads);
  for (int c = 0; c < rhs.cols(); ++c) {
    Eigen::MatrixXd alone = rhs.col(c);
    cholesky.solve_in_place(alone, 2);
    EXPECT_TRUE(alone.col(0) == one_thread.col(c)) << "column " << c;
  }
  EXPECT_TRUE(cholesky.solve(rhs.leftCols(2)) == one_thread.leftCols(2));
  EXPECT_TRUE(cholesky.solve(rhs.leftCols(6)) == one_thread.leftCols(6));
  EXPECT_TRUE(cholesky.solve(rhs) == one_thread);
  EXPECT_LT((one_thread - reference).cwiseAbs().maxCoeff(),
            1e-12 * reference.cwiseAbs().maxCoeff());
  return one_thread;
}

TEST(CholeskyParallelColumns, EachColumnIsTheSameBytesAloneOrInAnyGroupOnAnyThreadCount) {
  const Eigen::SparseMatrix<double> A = shifted_laplacian();
  const Eigen::MatrixXd rhs = random_matrix(A.rows(), 13, 31);
  expect_each_column_the_same_bytes(SparseCholesky(A, CholeskySolves::parallel_columns), rhs,
                                    SparseCholesky(A, CholeskySolves::supernodal).solve(rhs));
}

// Both kernels of the parallel solves (the portable one, and AVX2 with fused multiply-adds where
// the CPU has them) keep that contract, and they are really two: fused multiply-adds round
// differently.
TEST(CholeskyParallelColumns, BothKernelsGiveEachColumnTheSameBytesInAnyGroupOnAnyThreadCount) {
  const Eigen::SparseMatrix<double> A = shifted_laplacian();
  SparseCholesky cholesky(A, CholeskySolves::parallel_columns);
  const Eigen::MatrixXd rhs = random_matrix(A.rows(), 13, 37);
  const Eigen::MatrixXd reference = SparseCholesky(A, CholeskySolves::supernodal).solve(rhs);
  std::vector<Eigen::MatrixXd> results;
  for (const CholeskyKernel kernel : {CholeskyKernel::portable, CholeskyKernel::fused}) {
    if (!cholesky.use_kernel(kernel)) {
      ASSERT_EQ(kernel, CholeskyKernel::fused);
      std::printf("this CPU has no AVX2 and FMA: the fused kernel is not tested\n");
      continue;
    }
    results.push_back(expect_each_column_the_same_bytes(cholesky, rhs, reference));
  }
  if (results.size() == 2) {
    EXPECT_FALSE(results[0] == results[1]);
  }
  EXPECT_TRUE(cholesky.use_kernel(CholeskyKernel::automatic));
  SparseCholesky supernodal(A, CholeskySolves::supernodal);
  EXPECT_FALSE(supernodal.use_kernel(CholeskyKernel::fused));
  EXPECT_FALSE(supernodal.use_kernel(CholeskyKernel::portable));
  EXPECT_TRUE(supernodal.use_kernel(CholeskyKernel::automatic));
}

// Nested dissection is really used when asked for: on a mesh its factor is smaller than
// minimum degree's (fewer non-zeros: CHOLMOD's memory for it), and both solve the system to
// rounding, each the same on every run (METIS is seeded by a constant).
TEST(CholeskyOrdering, NestedDissectionLeavesASmallerFactorThatSolvesTheSameSystem) {
  const Eigen::SparseMatrix<double> A = shifted_laplacian();
  const SparseCholesky amd(A, CholeskySolves::parallel_columns, CholeskyOrdering::minimum_degree);
  const SparseCholesky metis(A, CholeskySolves::parallel_columns,
                             CholeskyOrdering::nested_dissection);
  EXPECT_LT(metis.memory_bytes(), amd.memory_bytes());
  const Eigen::MatrixXd rhs = random_matrix(A.rows(), 4, 21);
  const Eigen::MatrixXd x_amd = amd.solve(rhs), x_metis = metis.solve(rhs);
  EXPECT_LT((A * x_metis - rhs).norm() / rhs.norm(), 1e-12);
  EXPECT_LT((x_metis - x_amd).norm() / x_amd.norm(), 1e-12);
  const SparseCholesky again(A, CholeskySolves::parallel_columns,
                             CholeskyOrdering::nested_dissection);
  EXPECT_EQ(again.solve(rhs), x_metis);
}

// The 5-point Laplacian of a nx x ny grid plus the identity: SPD, with the pattern of a planar
// mesh. A strip (small ny) has a factor with little fill whatever the ordering.
Eigen::SparseMatrix<double> grid_matrix(int nx, int ny) {
  std::vector<Eigen::Triplet<double>> entries;
  const auto id = [nx](int x, int y) { return y * nx + x; };
  for (int y = 0; y < ny; ++y)
    for (int x = 0; x < nx; ++x) {
      double degree = 0;
      if (x + 1 < nx) {
        entries.emplace_back(id(x + 1, y), id(x, y), -1.0);
        entries.emplace_back(id(x, y), id(x + 1, y), -1.0);
      }
      if (y + 1 < ny) {
        entries.emplace_back(id(x, y + 1), id(x, y), -1.0);
        entries.emplace_back(id(x, y), id(x, y + 1), -1.0);
      }
      degree += (x > 0) + (x + 1 < nx) + (y > 0) + (y + 1 < ny);
      entries.emplace_back(id(x, y), id(x, y), degree + 1.0);
    }
  Eigen::SparseMatrix<double> A(nx * ny, nx * ny);
  A.setFromTriplets(entries.begin(), entries.end());
  return A;
}

// The default ordering's rule: from kNestedDissectionVertices rows on, nested dissection alone
// on both cores (split_nested_dissection: no AMD ordering first), below it CHOLMOD's default. On
// a 250k-row strip CHOLMOD's default keeps AMD's factor (its fill is small), so this tells the
// rule from the default; the factor, and so the solve, must be the very bytes of the explicit
// request's, and not those of METIS alone (the split path is taken).
TEST(CholeskyOrdering, LargeMatricesAreOrderedBySplitNestedDissectionByDefault) {
  const Eigen::SparseMatrix<double> A = grid_matrix(50'000, 5);
  ASSERT_GE(A.rows(), kNestedDissectionVertices);
  const Eigen::MatrixXd rhs = random_matrix(A.rows(), 2, 41);
  const SparseCholesky chosen(A);
  const SparseCholesky split(A, CholeskySolves::parallel_columns,
                             CholeskyOrdering::split_nested_dissection);
  const SparseCholesky metis(A, CholeskySolves::parallel_columns,
                             CholeskyOrdering::nested_dissection);
  EXPECT_TRUE(chosen.solve(rhs) == split.solve(rhs));
  EXPECT_EQ(chosen.memory_bytes(), split.memory_bytes());
  EXPECT_EQ(chosen.stats().ordering, CholeskyOrdering::split_nested_dissection);
  EXPECT_EQ(metis.stats().ordering, CholeskyOrdering::nested_dissection);
  EXPECT_FALSE(chosen.solve(rhs) == metis.solve(rhs));
  EXPECT_LT((A * chosen.solve(rhs) - rhs).norm() / rhs.norm(), 1e-12);
  // Below the threshold the default is CHOLMOD's, which for this strip is AMD.
  const Eigen::SparseMatrix<double> small = grid_matrix(20'000, 5);
  ASSERT_LT(small.rows(), kNestedDissectionVertices);
  const SparseCholesky small_chosen(small),
      small_amd(small, CholeskySolves::parallel_columns, CholeskyOrdering::minimum_degree);
  EXPECT_EQ(small_chosen.stats().ordering, CholeskyOrdering::minimum_degree);
  const Eigen::MatrixXd small_rhs = random_matrix(small.rows(), 2, 42);
  EXPECT_TRUE(small_chosen.solve(small_rhs) == small_amd.solve(small_rhs));
}

bool is_permutation(const std::vector<int>& perm, int n) {
  if (perm.size() != static_cast<size_t>(n)) return false;
  std::vector<char> seen(static_cast<size_t>(n), 0);
  for (const int v : perm) {
    if (v < 0 || v >= n || seen[static_cast<size_t>(v)]) return false;
    seen[static_cast<size_t>(v)] = 1;
  }
  return true;
}

void ignore_signal(int) {}

// The split ordering is fixed by the matrix: its parts are ordered by METIS one after the other
// on one thread and at once on two (each METIS call with its own random stream, ordering.cpp),
// to the same permutation every time; its factor is about as small as METIS alone's and solves
// the system; and the process's SIGTERM handler is still its own, flags and all, after either
// nested dissection (METIS_NodeND swaps it while it runs).
TEST(CholeskyOrdering, SplitNestedDissectionIsTheSameOnOneAndTwoThreads) {
  EXPECT_TRUE(concurrent_metis_is_safe());
  const Eigen::SparseMatrix<double> A = grid_matrix(250, 250);
  const int n = static_cast<int>(A.rows());
  struct sigaction handler {};
  handler.sa_handler = ignore_signal;
  handler.sa_flags = SA_RESTART;
  struct sigaction before {};
  sigaction(SIGTERM, &handler, &before);
  for (const int levels : {1, 2}) {
    const std::vector<int> one =
        split_nested_dissection(n, A.outerIndexPtr(), A.innerIndexPtr(), levels, 1);
    ASSERT_TRUE(is_permutation(one, n)) << levels << " levels";
    for (int repeat = 0; repeat < 3; ++repeat)
      EXPECT_EQ(split_nested_dissection(n, A.outerIndexPtr(), A.innerIndexPtr(), levels, 2), one)
          << levels << " levels, repeat " << repeat;
  }

  const int threads_before = omp_get_max_threads();
  const Eigen::MatrixXd rhs = random_matrix(n, 3, 43);
  omp_set_num_threads(1);
  const SparseCholesky on_one(A, CholeskySolves::parallel_columns,
                              CholeskyOrdering::split_nested_dissection);
  omp_set_num_threads(2);
  const SparseCholesky on_two(A, CholeskySolves::parallel_columns,
                              CholeskyOrdering::split_nested_dissection);
  omp_set_num_threads(threads_before);
  const SparseCholesky metis(A, CholeskySolves::parallel_columns,
                             CholeskyOrdering::nested_dissection);
  EXPECT_EQ(on_one.stats().ordering, CholeskyOrdering::split_nested_dissection);
  EXPECT_TRUE(on_one.solve(rhs) == on_two.solve(rhs));
  EXPECT_EQ(on_one.stats().factor_nonzeros, on_two.stats().factor_nonzeros);
  EXPECT_LT(on_one.stats().factor_nonzeros, 1.05 * metis.stats().factor_nonzeros);
  EXPECT_LT(on_one.stats().flops, 1.10 * metis.stats().flops);
  EXPECT_LT((A * on_one.solve(rhs) - rhs).norm() / rhs.norm(), 1e-12);
  struct sigaction after {};
  sigaction(SIGTERM, &before, &after);
  EXPECT_EQ(after.sa_handler, &ignore_signal);
  EXPECT_EQ(after.sa_flags & (SA_RESETHAND | SA_NODEFER | SA_RESTART), SA_RESTART);
}

// Two factorisations at once on two threads, as two service jobs run them, each ordered by
// METIS (through CHOLMOD, or split): each gives the very factor it gives alone, and the
// process's SIGTERM handler is still its own after them.
TEST(CholeskyOrdering, FactorisationsOnTwoThreadsAtOnceAreTheSameAsAlone) {
  const Eigen::SparseMatrix<double> A = grid_matrix(160, 160), B = grid_matrix(120, 220);
  const Eigen::MatrixXd rhs_a = random_matrix(A.rows(), 2, 44),
                        rhs_b = random_matrix(B.rows(), 2, 45);
  struct sigaction handler {};
  handler.sa_handler = ignore_signal;
  handler.sa_flags = SA_RESTART;
  struct sigaction before {};
  sigaction(SIGTERM, &handler, &before);
  for (const CholeskyOrdering ordering :
       {CholeskyOrdering::nested_dissection, CholeskyOrdering::split_nested_dissection}) {
    const auto solve = [&](const Eigen::SparseMatrix<double>& M, const Eigen::MatrixXd& rhs) {
      return SparseCholesky(M, CholeskySolves::parallel_columns, ordering).solve(rhs);
    };
    const Eigen::MatrixXd alone_a = solve(A, rhs_a), alone_b = solve(B, rhs_b);
    for (int round = 0; round < 3; ++round) {
      Eigen::MatrixXd at_once_a, at_once_b;
      std::thread first([&] { at_once_a = solve(A, rhs_a); });
      std::thread second([&] { at_once_b = solve(B, rhs_b); });
      first.join();
      second.join();
      EXPECT_TRUE(at_once_a == alone_a) << static_cast<int>(ordering) << ", round " << round;
      EXPECT_TRUE(at_once_b == alone_b) << static_cast<int>(ordering) << ", round " << round;
    }
  }
  struct sigaction after {};
  sigaction(SIGTERM, &before, &after);
  EXPECT_EQ(after.sa_handler, &ignore_signal);
  EXPECT_EQ(after.sa_flags & (SA_RESETHAND | SA_NODEFER | SA_RESTART), SA_RESTART);
}

// The restart's product in place: rows beyond one block of rows (and a short last block), a
// block with an outer stride, C narrower and wider than X's columns it replaces.
TEST(MultiplyInPlace, MatchesTheProductFormedApart) {
  const Eigen::Index n = 1500;  // three blocks of rows, the last one short
  Eigen::MatrixXd storage = random_matrix(n + 4, 12, 5);
  auto X = storage.block(2, 1, n, 10);
  const Eigen::MatrixXd before = storage;
  const Eigen::MatrixXd C = random_matrix(9, 7, 6);
  const Eigen::MatrixXd expected = Eigen::MatrixXd(X.leftCols(9)) * C;
  multiply_in_place(X, C);
  EXPECT_LT((Eigen::MatrixXd(X.leftCols(7)) - expected).cwiseAbs().maxCoeff(),
            1e-12 * expected.cwiseAbs().maxCoeff());
  EXPECT_EQ(X.rightCols(3), before.block(2, 8, n, 3));  // the columns past C's are kept
  EXPECT_EQ(storage.topRows(2), before.topRows(2));
  EXPECT_EQ(storage.bottomRows(2), before.bottomRows(2));
  EXPECT_THROW(multiply_in_place(X, random_matrix(11, 2, 7)), std::invalid_argument);
}

// Tall enough to be split over the threads, through blocks with outer strides, with beta != 0.
TEST(RowSplitGemm, MatchesEigenForBothShapes) {
  const Eigen::Index n = 40001;
  const Eigen::MatrixXd A_storage = random_matrix(n + 3, 12, 1),
                        B_storage = random_matrix(n + 5, 6, 2);
  const auto A = A_storage.block(2, 1, n, 9);
  const auto B = B_storage.block(1, 0, n, 5);

  Eigen::MatrixXd C_storage = random_matrix(11, 7, 3);
  const Eigen::MatrixXd C_before = C_storage;
  auto C = C_storage.block(1, 1, 9, 5);
  gemm(true, A, B, 0.5, -2.0, C);
  const Eigen::MatrixXd expected_tn = 0.5 * A.transpose() * B - 2.0 * C_before.block(1, 1, 9, 5);
  EXPECT_LT((Eigen::MatrixXd(C) - expected_tn).cwiseAbs().maxCoeff(),
            1e-9 * expected_tn.cwiseAbs().maxCoeff());
  EXPECT_EQ(C_storage.col(0), C_before.col(0));  // outside the block: untouched
  EXPECT_EQ(C_storage.row(10), C_before.row(10));

  const Eigen::MatrixXd small = random_matrix(9, 4, 4);
  Eigen::MatrixXd D_storage = random_matrix(n + 4, 6, 5);
  const Eigen::MatrixXd D_before = D_storage;
  auto D = D_storage.block(3, 2, n, 4);
  gemm(false, A, small, -1.0, 1.0, D);
  const Eigen::MatrixXd expected_nn = D_before.block(3, 2, n, 4) - A * small;
  EXPECT_LT((Eigen::MatrixXd(D) - expected_nn).cwiseAbs().maxCoeff(),
            1e-12 * expected_nn.cwiseAbs().maxCoeff());
  EXPECT_EQ(D_storage.topRows(3), D_before.topRows(3));
  EXPECT_EQ(D_storage.col(1), D_before.col(1));

  EXPECT_LT((product_tn(A, B) - A.transpose() * B).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((product_nn(A, small) - A * small).cwiseAbs().maxCoeff(), 1e-12);
}

// Both ways of running the narrow products (lapmesh's own AVX2 kernels and OpenBLAS) against a
// product summed in long double, to rounding: every column-group and row-tile remainder of the
// kernels (m and w from 1 up, past kNarrowColumns where the BLAS takes over), row counts with
// every remainder, one part and many, outer strides, alpha and beta.
TEST(NarrowKernels, BothPathsMatchAReferenceProductToRounding) {
  if (!(__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")))
    GTEST_SKIP() << "no AVX2 and FMA: only the BLAS runs";
  auto reference = [](const Eigen::MatrixXd& left, const Eigen::MatrixXd& right) {
    Eigen::MatrixXd product(left.rows(), right.cols()), bound(left.rows(), right.cols());
    for (Eigen::Index i = 0; i < left.rows(); ++i)
      for (Eigen::Index j = 0; j < right.cols(); ++j) {
        long double sum = 0, magnitude = 0;
        for (Eigen::Index k = 0; k < left.cols(); ++k) {
          sum += static_cast<long double>(left(i, k)) * right(k, j);
          magnitude += std::abs(static_cast<long double>(left(i, k)) * right(k, j));
        }
        product(i, j) = static_cast<double>(sum);
        bound(i, j) = static_cast<double>(magnitude);
      }
    return std::pair{product, bound};
  };
  // |error| <= a few (inner length) eps |A| |B| would do; this is tighter on the sums' tree.
  auto expect_close = [](const Eigen::MatrixXd& got, const Eigen::MatrixXd& expected,
                         const Eigen::MatrixXd& bound, Eigen::Index inner) {
    const double tolerance = 4.0 * std::sqrt(static_cast<double>(inner) + 1.0) * 2.3e-16;
    EXPECT_TRUE(((got - expected).array().abs() <= tolerance * bound.array() + 1e-300).all())
        << (got - expected).cwiseAbs().maxCoeff();
  };
  unsigned seed = 10;
  for (const NarrowKernels kernels : {NarrowKernels::own, NarrowKernels::blas}) {
    set_narrow_kernels(kernels);
    EXPECT_EQ(own_narrow_kernels_active(), kernels == NarrowKernels::own);
    for (const Eigen::Index n : {Eigen::Index{1}, Eigen::Index{7}, Eigen::Index{23},
                                 Eigen::Index{1001}, Eigen::Index{9000 * 4 + 3}}) {
      for (const auto& [m, w] : std::vector<std::pair<Eigen::Index, Eigen::Index>>{{1, 1},
                                                                                   {2, 3},
                                                                                   {3, 4},
                                                                                   {4, 5},
                                                                                   {5, 8},
                                                                                   {9, 7},
                                                                                   {13, 16},
                                                                                   {6, 17},
                                                                                   {31, 2},
                                                                                   {20, 8},
                                                                                   {40, 13}}) {
        const Eigen::MatrixXd A_storage = random_matrix(n + 3, m + 2, ++seed);
        const Eigen::MatrixXd B_storage = random_matrix(n + 2, w + 1, ++seed);
        const auto A = A_storage.block(1, 2, n, m);
        const auto B = B_storage.block(2, 1, n, w);
        const Eigen::MatrixXd At = Eigen::MatrixXd(A).transpose();
        const auto [tn, tn_bound] = reference(At, Eigen::MatrixXd(B));
        expect_close(product_tn(A, B), tn, tn_bound, n);

        Eigen::MatrixXd C_storage = random_matrix(m + 2, w + 3, ++seed);
        const Eigen::MatrixXd C_before = C_storage;
        auto C = C_storage.block(1, 2, m, w);
        gemm(true, A, B, 0.5, -2.0, C);
        expect_close(C, 0.5 * tn - 2.0 * C_before.block(1, 2, m, w),
                     0.5 * tn_bound + 2.0 * C_before.block(1, 2, m, w).cwiseAbs(), n);
        EXPECT_EQ(C_storage.col(0), C_before.col(0));
        EXPECT_EQ(C_storage.row(m + 1), C_before.row(m + 1));

        const Eigen::MatrixXd small = random_matrix(m, w, ++seed);
        const auto [nn, nn_bound] = reference(Eigen::MatrixXd(A), small);
        expect_close(product_nn(A, small), nn, nn_bound, m);
        Eigen::MatrixXd D_storage = random_matrix(n + 4, w + 2, ++seed);
        const Eigen::MatrixXd D_before = D_storage;
        auto D = D_storage.block(3, 1, n, w);
        gemm(false, A, small, -1.0, 1.0, D);
        expect_close(D, D_before.block(3, 1, n, w) - nn,
                     D_before.block(3, 1, n, w).cwiseAbs() + nn_bound, m);
        EXPECT_EQ(D_storage.topRows(3), D_before.topRows(3));
        EXPECT_EQ(D_storage.bottomRows(1), D_before.bottomRows(1));
        EXPECT_EQ(D_storage.col(0), D_before.col(0));

        if (w <= m) {
          Eigen::MatrixXd X_storage = A_storage;
          auto X = X_storage.block(1, 2, n, m);
          const Eigen::MatrixXd square = random_matrix(m, w, ++seed);
          const auto [in_place, in_place_bound] = reference(Eigen::MatrixXd(A), square);
          multiply_in_place(X, square);
          expect_close(X.leftCols(w), in_place, in_place_bound, m);
          EXPECT_EQ(X.rightCols(m - w), A.rightCols(m - w));
        }
      }
    }
  }
  set_narrow_kernels(NarrowKernels::own);
}

// The thread count never changes the arithmetic (docs/eigenbasis.md, "Determinism"): the same
// products and solves, bit for bit, on one thread and on two. Sizes past several parts of the
// BLAS split (kSplitRows rows each), and CHOLMOD's column groups of every size the eigensolver
// uses.
TEST(ThreadCount, ProductsAndSolvesAreTheSameBitsOnOneAndTwoThreads) {
  const int threads_before = omp_get_max_threads();
  const Eigen::Index n = 40001;
  const Eigen::MatrixXd A = random_matrix(n, 9, 1), B = random_matrix(n, 5, 2),
                        small = random_matrix(9, 4, 3);
  const Eigen::SparseMatrix<double> L = shifted_laplacian();
  const SparseCholesky cholesky(L);
  const Eigen::MatrixXd rhs = random_matrix(L.rows(), 8, 4);
  struct Results {
    Eigen::MatrixXd tn, nn, in_place, gram, solved4, solved8;
  };
  auto compute = [&](int threads) {
    omp_set_num_threads(threads);
    Results r;
    r.tn = product_tn(A, B);
    r.nn = product_nn(A, small);
    r.in_place = A;
    multiply_in_place(r.in_place, small);
    r.gram = A.transpose() * A;  // Eigen's own product
    r.solved4 = rhs.leftCols(4);
    cholesky.solve_in_place(r.solved4, threads);
    r.solved8 = rhs;
    cholesky.solve_in_place(r.solved8, threads);
    return r;
  };
  // Both ways of running the narrow products (the own kernels where the CPU has them).
  for (const NarrowKernels kernels : {NarrowKernels::own, NarrowKernels::blas}) {
    set_narrow_kernels(kernels);
    const Results one = compute(1), two = compute(2);
    EXPECT_TRUE(one.tn == two.tn);
    EXPECT_TRUE(one.nn == two.nn);
    EXPECT_TRUE(one.in_place == two.in_place);
    EXPECT_TRUE(one.gram == two.gram);
    EXPECT_TRUE(one.solved4 == two.solved4);
    EXPECT_TRUE(one.solved8 == two.solved8);
  }
  set_narrow_kernels(NarrowKernels::own);
  omp_set_num_threads(threads_before);
}

TEST(HugePages, AdviceLeavesTheContents) {
  Eigen::MatrixXd matrix = random_matrix(300000, 3, 6);
  const Eigen::MatrixXd copy = matrix;
  advise_huge_pages(matrix);
  EXPECT_EQ(matrix, copy);
  matrix.setConstant(2.0);
  EXPECT_EQ(matrix.sum(), 2.0 * 900000);
}

}  // namespace
}  // namespace lapmesh
