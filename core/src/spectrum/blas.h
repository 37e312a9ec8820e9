#pragma once
// Dense products of tall-skinny matrices (n x p with n >> p) through the BLAS, cut by rows into
// parts fixed by the shapes (never by the thread count, so the result is the same bits on any
// number of threads) that run on the OpenMP threads. (Eigen's own GEMM, built without -march, runs
// these shapes far slower than OpenBLAS: docs/performance.md.) With OpenBLAS these run fastest on
// one BLAS thread each (lapmesh/tuning.h).
#include <Eigen/Core>

namespace lapmesh {

// C = alpha op(A) B + beta C, with op(A) = A^T when transpose_a.
void gemm(bool transpose_a, const Eigen::Ref<const Eigen::MatrixXd>& A,
          const Eigen::Ref<const Eigen::MatrixXd>& B, double alpha, double beta,
          Eigen::Ref<Eigen::MatrixXd> C);

// A^T B and A B.
Eigen::MatrixXd product_tn(const Eigen::Ref<const Eigen::MatrixXd>& A,
                           const Eigen::Ref<const Eigen::MatrixXd>& B);
Eigen::MatrixXd product_nn(const Eigen::Ref<const Eigen::MatrixXd>& A,
                           const Eigen::Ref<const Eigen::MatrixXd>& B);

// X.leftCols(C.cols()) = X.leftCols(C.rows()) C in place, block of rows by block of rows (each
// row of the product needs only the same row of X), so no second n-row matrix is held;
// C.cols() <= X.cols(). Blocks run on the OpenMP threads.
void multiply_in_place(Eigen::Ref<Eigen::MatrixXd> X, const Eigen::Ref<const Eigen::MatrixXd>& C);

}  // namespace lapmesh
