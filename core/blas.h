#pragma once
// Dense products of tall-skinny matrices (n x p with n >> p) through the BLAS, split over the
// OpenMP threads by rows. (Eigen's own GEMM, built without -march, runs these shapes about 10x
// slower than OpenBLAS.)
//
// OpenBLAS's own threading is switched off process-wide on first use: it splits these shapes
// poorly (on 50k x 124 by 50k x 4, A^T B then A C took 4.9 ms on its 2 threads, 2.9 ms as two
// single-threaded calls on row halves), and its idle threads spin in sched_yield, taking the
// cores from the OpenMP threads of the sparse solves and products.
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

// Switches OpenBLAS (when it is the BLAS) to one thread and stops its worker threads;
// idempotent. lapmesh parallelises around its BLAS calls instead (see above). The first call
// must come before other threads use the BLAS: lapmesh's main makes it first thing, and the
// products and factorisations here make it too for programs that link core alone.
void use_single_threaded_blas();

}  // namespace lapmesh
