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
//    (two concurrent 1-column solves took 4.7x as long as one). On nefertiti.obj (50k vertices,
//    the shifted Laplacian) a 4-column solve takes 8.8 ms supernodal, 4.0 ms as two concurrent
//    simplicial 2-column solves.
//  - supernodal: one solve through the BLAS, for denser factors, where streaming the factor once
//    beats streaming it per thread: the bi-Laplacian editing system's 3-column move took 29 ms
//    this way and 36 ms split over 2 threads (100k free vertices).
enum class CholeskySolves { parallel_columns, supernodal };

class SparseCholesky {
 public:
  // Factorises `matrix` (its lower triangle is read). Throws NotPositiveDefinite.
  explicit SparseCholesky(const Eigen::SparseMatrix<double>& matrix,
                          CholeskySolves solves = CholeskySolves::parallel_columns);
  ~SparseCholesky();
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  // B <- A^-1 B. Calls are serialised (the solve workspaces are the factor's own).
  void solve_in_place(Eigen::Ref<Eigen::MatrixXd> B) const;
  Eigen::MatrixXd solve(const Eigen::MatrixXd& rhs) const;
  Eigen::Index size() const { return size_; }

 private:
  struct State;
  std::unique_ptr<State> state_;
  Eigen::Index size_ = 0;
  mutable std::mutex mutex_;
};

}  // namespace lapmesh
