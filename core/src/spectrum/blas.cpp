#include "spectrum/blas.h"

#include <algorithm>
#include <stdexcept>
#include <vector>

#include <omp.h>

extern "C" void dgemm_(const char* transa, const char* transb, const int* m, const int* n,
                       const int* k, const double* alpha, const double* a, const int* lda,
                       const double* b, const int* ldb, const double* beta, double* c,
                       const int* ldc);

namespace lapmesh {
namespace {

// The long side is cut into parts of at least this many rows (one call below twice as many:
// cheaper than a parallel region; well above it the split pays, as it already does on an
// 11k-vertex mesh's eigenbasis: docs/performance.md).
constexpr Eigen::Index kSplitRows = 2048;
// At most this many parts. The parts, and so every sum, depend on the shapes alone, never on the
// thread count (docs/eigenbasis.md, "Determinism"): threads take whole parts. A power of two, so
// 1, 2, 4, 8 or 16 threads share them evenly; more threads than parts wait.
constexpr Eigen::Index kMaxParts = 16;
// multiply_in_place's rows per block: the block's product (rows x C.cols()) stays in cache.
constexpr Eigen::Index kInPlaceRows = 512;

void call_gemm(bool transpose_a, int m, int n, int k, double alpha, const double* a, int lda,
               const double* b, int ldb, double beta, double* c, int ldc) {
  dgemm_(transpose_a ? "T" : "N", "N", &m, &n, &k, &alpha, a, &lda, b, &ldb, &beta, c, &ldc);
}

// How many parts a product whose long side has `rows` rows is cut into: the largest power of two
// with at least kSplitRows rows a part, at most kMaxParts.
Eigen::Index part_count(Eigen::Index rows) {
  Eigen::Index parts = 1;
  while (parts < kMaxParts && rows / (2 * parts) >= kSplitRows) parts *= 2;
  return parts;
}

int threads_for(Eigen::Index parts) {
  return static_cast<int>(std::min<Eigen::Index>(parts, std::max(1, omp_get_max_threads())));
}

}  // namespace

void gemm(bool transpose_a, const Eigen::Ref<const Eigen::MatrixXd>& A,
          const Eigen::Ref<const Eigen::MatrixXd>& B, double alpha, double beta,
          Eigen::Ref<Eigen::MatrixXd> C) {
  const int m = static_cast<int>(C.rows()), n = static_cast<int>(C.cols());
  const Eigen::Index inner = B.rows();
  if (m == 0 || n == 0) return;
  if (inner == 0) {
    C *= beta;
    return;
  }
  const int lda = static_cast<int>(A.outerStride()), ldb = static_cast<int>(B.outerStride());
  const int ldc = static_cast<int>(C.outerStride());
  const Eigen::Index long_side = transpose_a ? inner : m;  // the dimension cut into parts
  const Eigen::Index parts = part_count(long_side);
  if (parts == 1) {
    call_gemm(transpose_a, m, n, static_cast<int>(inner), alpha, A.data(), lda, B.data(), ldb, beta,
              C.data(), ldc);
    return;
  }
  if (!transpose_a) {
    // Row blocks of A and C are independent products.
#pragma omp parallel for schedule(static) num_threads(threads_for(parts))
    for (Eigen::Index part = 0; part < parts; ++part) {
      const int begin = static_cast<int>(m * part / parts);
      const int end = static_cast<int>(m * (part + 1) / parts);
      call_gemm(false, end - begin, n, static_cast<int>(inner), alpha, A.data() + begin, lda,
                B.data(), ldb, beta, C.data() + begin, ldc);
    }
    return;
  }
  // A^T B: each part is a block of the inner dimension; the first goes into C, the others' sums
  // are added to it in part order.
  std::vector<Eigen::MatrixXd> partial(static_cast<size_t>(parts - 1));
#pragma omp parallel for schedule(static) num_threads(threads_for(parts))
  for (Eigen::Index part = 0; part < parts; ++part) {
    const Eigen::Index begin = inner * part / parts, end = inner * (part + 1) / parts;
    const int length = static_cast<int>(end - begin);
    if (part == 0) {
      call_gemm(true, m, n, length, alpha, A.data(), lda, B.data(), ldb, beta, C.data(), ldc);
    } else {
      Eigen::MatrixXd& sum = partial[static_cast<size_t>(part - 1)];
      sum.resize(m, n);
      call_gemm(true, m, n, length, alpha, A.col(0).data() + begin, lda, B.data() + begin, ldb, 0.0,
                sum.data(), m);
    }
  }
  for (const Eigen::MatrixXd& sum : partial) C += sum;
}

Eigen::MatrixXd product_tn(const Eigen::Ref<const Eigen::MatrixXd>& A,
                           const Eigen::Ref<const Eigen::MatrixXd>& B) {
  Eigen::MatrixXd C(A.cols(), B.cols());
  gemm(true, A, B, 1.0, 0.0, C);
  return C;
}

Eigen::MatrixXd product_nn(const Eigen::Ref<const Eigen::MatrixXd>& A,
                           const Eigen::Ref<const Eigen::MatrixXd>& B) {
  Eigen::MatrixXd C(A.rows(), B.cols());
  gemm(false, A, B, 1.0, 0.0, C);
  return C;
}

void multiply_in_place(Eigen::Ref<Eigen::MatrixXd> X, const Eigen::Ref<const Eigen::MatrixXd>& C) {
  const Eigen::Index n = X.rows(), inner = C.rows(), columns = C.cols();
  if (columns == 0 || n == 0) return;
  if (columns > X.cols() || inner > X.cols())
    throw std::invalid_argument("multiply_in_place: C does not fit X");
  if (inner == 0) {
    X.leftCols(columns).setZero();
    return;
  }
  const Eigen::Index blocks = (n + kInPlaceRows - 1) / kInPlaceRows;
  const int ldx = static_cast<int>(X.outerStride()), ldc = static_cast<int>(C.outerStride());
#pragma omp parallel num_threads(threads_for(blocks))
  {
    Eigen::MatrixXd product(kInPlaceRows, columns);
#pragma omp for schedule(static)
    for (Eigen::Index block = 0; block < blocks; ++block) {
      const Eigen::Index begin = block * kInPlaceRows, rows = std::min(kInPlaceRows, n - begin);
      call_gemm(false, static_cast<int>(rows), static_cast<int>(columns), static_cast<int>(inner),
                1.0, X.data() + begin, ldx, C.data(), ldc, 0.0, product.data(),
                static_cast<int>(kInPlaceRows));
      X.block(begin, 0, rows, columns) = product.topRows(rows);
    }
  }
}

}  // namespace lapmesh
