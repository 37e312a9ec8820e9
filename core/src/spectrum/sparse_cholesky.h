#pragma once
// Sparse Cholesky factor of a symmetric positive definite matrix (CHOLMOD), factorised once and
// solved many times with blocks of right-hand sides.
#include <memory>
#include <mutex>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "lapmesh/error.h"

namespace lapmesh {

// How the solves run. The factor is always computed supernodal (BLAS-3, the fast way to
// factorise).
//  - parallel_columns: the factor is then converted to simplicial form, whose solve calls no
//    BLAS, so groups of right-hand-side columns are solved on separate threads at once.
//    Supernodal solves cannot be run so: their many small BLAS calls serialise inside OpenBLAS
//    (two concurrent solves take several times as long as one). For the eigensolver's shifted
//    Laplacian, two concurrent simplicial solves of half the columns each are much faster than
//    one supernodal solve of the whole block (docs/performance.md).
//  - supernodal: one solve through the BLAS, for denser factors, where streaming the factor once
//    beats streaming it per thread, as for the bi-Laplacian editing system (docs/performance.md).
enum class CholeskySolves { parallel_columns, supernodal };

// The fill-reducing ordering of the factor.
//  - minimum_degree: AMD, CHOLMOD's default, cheap to compute; what the eigensolver and the
//    editors use.
//  - nested_dissection: METIS (graph bisection by separators). On large 2-manifold meshes it
//    leaves fewer non-zeros in the factor (the memory-bound solves read fewer bytes) and needs
//    fewer factorisation flops, for a serial ordering that costs more than AMD's; at the sizes
//    measured so far that cost ate the gain (docs/eigenbasis.md). CHOLMOD without METIS, or
//    when its METIS interface declines (as on a 556k-vertex mesh), orders by AMD instead.
enum class CholeskyOrdering { minimum_degree, nested_dissection };

class SparseCholesky {
 public:
  // Factorises `matrix` (its lower triangle is read). Throws NotPositiveDefinite.
  explicit SparseCholesky(const Eigen::SparseMatrix<double>& matrix,
                          CholeskySolves solves = CholeskySolves::parallel_columns,
                          CholeskyOrdering ordering = CholeskyOrdering::minimum_degree);
  ~SparseCholesky();
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  // B <- A^-1 B. Calls are serialised (the solve workspaces are the factor's own). With
  // parallel_columns, groups of columns fixed by B's column count (so the same bits on any
  // number of threads) on at most `max_threads` threads (0 = as many as there are workspaces).
  // B must have size() rows: std::invalid_argument otherwise, a programming error (every caller
  // sizes B from the matrix it factorised; no input reaches this unchecked), not a lapmesh::Error.
  void solve_in_place(Eigen::Ref<Eigen::MatrixXd> B, int max_threads = 0) const;
  Eigen::MatrixXd solve(const Eigen::MatrixXd& rhs) const;
  Eigen::Index size() const { return size_; }
  // Bytes CHOLMOD holds for it now: the factor and the solve workspaces.
  std::size_t memory_bytes() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
  Eigen::Index size_ = 0;
  mutable std::mutex mutex_;
};

}  // namespace lapmesh
