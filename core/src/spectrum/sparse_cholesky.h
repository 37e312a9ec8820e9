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
//  - parallel_columns: CHOLMOD's supernodal factor is solved by lapmesh's own kernel, which calls
//    no BLAS, so groups of right-hand-side columns are solved on separate threads at once; each
//    group's columns are interleaved row by row, so one pass over the factor serves up to 8 of
//    them, and a supernode's rows below are updated (forward) or read (backward) once for all
//    its columns.
//    CHOLMOD's own supernodal solves cannot be run so: their many small BLAS calls serialise
//    inside OpenBLAS (two concurrent solves take several times as long as one). For the
//    eigensolver's shifted Laplacian, two concurrent solves of half the columns each in
//    lapmesh's kernel are much faster than one CHOLMOD solve of the whole block
//    (docs/performance.md, docs/eigenbasis.md). Each column comes out the same bytes whichever
//    group, pass and thread solves it.
//  - supernodal: one CHOLMOD solve through the BLAS, for denser factors, where streaming the
//    factor once beats streaming it per thread, as for the bi-Laplacian editing system
//    (docs/performance.md).
enum class CholeskySolves { parallel_columns, supernodal };

// The fill-reducing ordering of the factor.
//  - automatic: split_nested_dissection from kNestedDissectionVertices rows on, below that
//    CHOLMOD's default (AMD, then METIS as well when AMD's factor is dense, the smaller factor
//    kept). On the meshes measured, the default kept AMD's factor up to 200k vertices and
//    METIS's from 556k on, after paying for both orderings; from the threshold on, nested
//    dissection alone gives a factor as small without AMD's ordering, and the split one
//    computes it on both cores (docs/eigenbasis.md). What the eigensolver, the editors and the
//    filters use.
//  - minimum_degree: AMD alone, cheap to compute.
//  - nested_dissection: METIS alone (graph bisection by separators), on one thread. On large
//    2-manifold meshes it leaves fewer non-zeros in the factor (the memory-bound solves read
//    fewer bytes) and needs fewer factorisation flops, for a serial ordering that costs more
//    than AMD's; below a few hundred thousand vertices that cost ate the gain. CHOLMOD without
//    METIS orders by AMD instead.
//  - split_nested_dissection: the same method with its first separator computed alone and the
//    two parts it leaves ordered by METIS at once on two threads (spectrum/ordering.h): a
//    different permutation from nested_dissection's (METIS's random choices differ), of the
//    same quality, fixed by the matrix whatever the thread count. Without METIS, AMD.
enum class CholeskyOrdering {
  automatic,
  minimum_degree,
  nested_dissection,
  split_nested_dissection
};

// The kernel of the parallel_columns solves: the same code compiled twice.
//  - automatic: fused when the CPU has AVX2 and FMA, portable otherwise (what every caller gets).
//  - portable: SSE2 (x86-64's baseline), a multiply then an add.
//  - fused: AVX2 registers and fused multiply-adds (one rounding instead of two).
// The two round differently; each gives a column the same bytes whichever group, pass and
// thread solves it, so a machine's answers do not depend on the thread count.
enum class CholeskyKernel { automatic, portable, fused };

// Rows from which `automatic` orders by nested dissection alone (split_nested_dissection).
constexpr long kNestedDissectionVertices = 250'000;

// What the construction did: the ordering CHOLMOD used, the factor's size and work (from the
// symbolic analysis, so independent of the machine) and the seconds of the analysis (the
// ordering and CHOLMOD's symbolic analysis) and of the numeric factorisation, wall and this
// thread's CPU (so the split ordering's other thread is not in analysis_cpu_seconds).
struct CholeskyStats {
  CholeskyOrdering ordering = CholeskyOrdering::minimum_degree;  // never automatic
  double factor_nonzeros = 0;  // of L, the diagonal included (CHOLMOD's lnz)
  double flops = 0;            // of the factorisation (CHOLMOD's fl)
  double analysis_seconds = 0, analysis_cpu_seconds = 0;
  // split_nested_dissection only: the part of the analysis that computed the permutation
  // (the rest is CHOLMOD's etree, postorder, column counts and supernodal symbolic analysis).
  double ordering_seconds = 0;
  double factorization_seconds = 0, factorization_cpu_seconds = 0;
};

class SparseCholesky {
 public:
  // Factorises `matrix` (its lower triangle is read). Throws NotPositiveDefinite.
  explicit SparseCholesky(const Eigen::SparseMatrix<double>& matrix,
                          CholeskySolves solves = CholeskySolves::parallel_columns,
                          CholeskyOrdering ordering = CholeskyOrdering::automatic);
  ~SparseCholesky();
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  // B <- A^-1 B. Calls are serialised (the solve workspaces are the factor's own). With
  // parallel_columns, at most `max_threads` threads (0 = as many as there are workspaces, one
  // per OpenMP thread at construction); the result does not depend on it.
  // B must have size() rows: std::invalid_argument otherwise, a programming error (every caller
  // sizes B from the matrix it factorised; no input reaches this unchecked), not a lapmesh::Error.
  void solve_in_place(Eigen::Ref<Eigen::MatrixXd> B, int max_threads = 0) const;
  Eigen::MatrixXd solve(const Eigen::MatrixXd& rhs) const;
  Eigen::Index size() const { return size_; }
  // Bytes CHOLMOD holds for it now: the factor and the solve workspaces.
  std::size_t memory_bytes() const;
  const CholeskyStats& stats() const { return stats_; }
  // Switches the parallel_columns solves' kernel (for tests). False if the CPU lacks it (fused)
  // or the solves are supernodal (fused or portable).
  bool use_kernel(CholeskyKernel kernel);

 private:
  struct State;
  std::unique_ptr<State> state_;
  Eigen::Index size_ = 0;
  CholeskyStats stats_;
  mutable std::mutex mutex_;
};

}  // namespace lapmesh
