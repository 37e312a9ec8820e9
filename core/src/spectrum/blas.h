#pragma once
// Dense products of tall-skinny matrices (n x p with n >> p) through the BLAS, split over the
// OpenMP threads by rows. (Eigen's own GEMM, built without -march, runs these shapes far slower
// than OpenBLAS: docs/performance.md.)
// With OpenBLAS these run fastest on one BLAS thread each (lapmesh/tuning.h).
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

}  // namespace lapmesh
