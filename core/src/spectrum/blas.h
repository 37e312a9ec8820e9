#pragma once
// Dense products of tall-skinny matrices (n x p with n >> p), through lapmesh's own kernels for
// the narrow ones (below) and the BLAS for the others, cut by rows into parts fixed by the
// shapes (never by the thread count, so the result is the same bits on any number of threads)
// that run on the OpenMP threads. (Eigen's own GEMM, built without -march, runs
// these shapes far slower than OpenBLAS: docs/performance.md.) With OpenBLAS these run fastest on
// one BLAS thread each (lapmesh/tuning.h).
#include <Eigen/Core>

namespace lapmesh {

// Products whose B (A B) or whose result (A^T B) has at most this many columns, the eigensolver's
// blocks, run in lapmesh's own kernels where the CPU has AVX2 and FMA: OpenBLAS's general GEMM
// runs these tall-skinny shapes well below the memory's speed (docs/eigenbasis.md, "The
// orthogonalisation's own kernels"). The others, one narrow shape where OpenBLAS measured
// faster, and every product on a CPU without AVX2 and FMA go through the BLAS.
constexpr Eigen::Index kNarrowColumns = 16;

enum class NarrowKernels { own, blas };
// Which code runs the narrow products (default: own, where the CPU allows). For tests and
// benchmarks, which compare both; not thread-safe against products running meanwhile.
void set_narrow_kernels(NarrowKernels kernels);
// Whether the narrow products run in the own kernels now.
bool own_narrow_kernels_active();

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
