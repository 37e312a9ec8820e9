#include "spectrum/sparse_cholesky.h"

#include <algorithm>
#include <mutex>
#include <vector>

#include <omp.h>

#include "spectrum/blas.h"

#include <cholmod.h>

namespace lapmesh {

// One per thread that solves: CHOLMOD's solve workspace lives in its cholmod_common and in the
// dense buffers it keeps between calls (reused, so no fresh pages per solve).
struct SolveWorkspace {
  cholmod_common common;
  cholmod_dense* x = nullptr;
  cholmod_dense* y = nullptr;
  cholmod_dense* e = nullptr;
  SolveWorkspace() {
    cholmod_start(&common);
    common.print = 0;
  }
  ~SolveWorkspace() {
    cholmod_free_dense(&x, &common);
    cholmod_free_dense(&y, &common);
    cholmod_free_dense(&e, &common);
    cholmod_finish(&common);
  }
  SolveWorkspace(const SolveWorkspace&) = delete;
  SolveWorkspace& operator=(const SolveWorkspace&) = delete;
};

struct SparseCholesky::State {
  cholmod_common common;
  cholmod_factor* factor = nullptr;
  std::vector<std::unique_ptr<SolveWorkspace>> workspaces;
  State() {
    cholmod_start(&common);
    common.print = 0;  // failures become exceptions
  }
  ~State() {
    cholmod_free_factor(&factor, &common);
    cholmod_finish(&common);
  }
};

SparseCholesky::SparseCholesky(const Eigen::SparseMatrix<double>& matrix, CholeskySolves solves,
                               CholeskyOrdering ordering)
    : state_(std::make_unique<State>()), size_(matrix.rows()) {
  Eigen::SparseMatrix<double> compressed;
  const Eigen::SparseMatrix<double>* source = &matrix;
  if (!matrix.isCompressed()) {
    compressed = matrix;
    compressed.makeCompressed();
    source = &compressed;
  }
  // A read-only view (CHOLMOD's API is not const-correct); stype -1: the lower triangle is read.
  cholmod_sparse view{};
  view.nrow = static_cast<size_t>(source->rows());
  view.ncol = static_cast<size_t>(source->cols());
  view.nzmax = static_cast<size_t>(source->nonZeros());
  view.p = const_cast<int*>(source->outerIndexPtr());
  view.i = const_cast<int*>(source->innerIndexPtr());
  view.x = const_cast<double*>(source->valuePtr());
  view.stype = -1;
  view.itype = CHOLMOD_INT;
  view.xtype = CHOLMOD_REAL;
  view.dtype = CHOLMOD_DOUBLE;
  view.sorted = 1;
  view.packed = 1;

  cholmod_common& common = state_->common;
  common.supernodal = CHOLMOD_SUPERNODAL;
  if (ordering == CholeskyOrdering::nested_dissection) {
    // Only METIS (the default would try AMD and METIS only for far denser factors). METIS is
    // seeded by a constant, so the ordering, and the factor, are the same on every run.
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_METIS;
  }
  state_->factor = cholmod_analyze(&view, &common);
  if (!state_->factor && common.status == CHOLMOD_NOT_INSTALLED) {  // CHOLMOD built without METIS
    common.nmethods = 0;
    common.status = CHOLMOD_OK;
    state_->factor = cholmod_analyze(&view, &common);
  }
  if (!state_->factor) throw SolverError("sparse Cholesky: analysis failed (out of memory?)");
  cholmod_factorize(&view, state_->factor, &common);
  if (common.status == CHOLMOD_NOT_POSDEF || state_->factor->minor < state_->factor->n)
    throw NotPositiveDefinite("sparse Cholesky: the matrix is not positive definite");
  if (common.status != CHOLMOD_OK) throw SolverError("sparse Cholesky: factorisation failed");
  int solvers = 1;
  if (solves == CholeskySolves::parallel_columns) {
    if (!cholmod_change_factor(CHOLMOD_REAL, /*to_ll=*/1, /*to_super=*/0, /*to_packed=*/1,
                               /*to_monotonic=*/1, state_->factor, &common))
      throw SolverError("sparse Cholesky: converting the factor failed (out of memory?)");
    solvers = std::max(1, omp_get_max_threads());
  }
  for (int t = 0; t < solvers; ++t)
    state_->workspaces.push_back(std::make_unique<SolveWorkspace>());
}

SparseCholesky::~SparseCholesky() = default;

namespace {

// CHOLMOD's simplicial solve takes a call's columns four at a time, and its kernels for one, two,
// three and four columns round differently: a column's bits depend on the group it is solved in.
// So the groups are fixed by the column count alone, never by the threads (docs/eigenbasis.md,
// "Determinism"): runs of kGroupColumns (CHOLMOD's own chunks), except that a block of at most
// kGroupColumns is cut in two halves, so that two cores share the eigensolver's blocks of four.
// Threads take whole groups.
constexpr Eigen::Index kGroupColumns = 4;

Eigen::Index column_group_width(Eigen::Index columns) {
  return columns <= kGroupColumns ? (columns + 1) / 2 : kGroupColumns;
}

}  // namespace

void SparseCholesky::solve_in_place(Eigen::Ref<Eigen::MatrixXd> B, int max_threads) const {
  if (B.rows() != size_)
    throw std::invalid_argument("sparse Cholesky: right-hand side has the wrong size");
  std::lock_guard<std::mutex> lock(mutex_);
  const Eigen::Index columns = B.cols();
  if (columns == 0) return;
  // A supernodal factor has one workspace: one call, which takes the columns four at a time.
  const Eigen::Index width = state_->factor->is_super ? columns : column_group_width(columns);
  const Eigen::Index groups = (columns + width - 1) / width;
  Eigen::Index solvers = static_cast<Eigen::Index>(state_->workspaces.size());
  if (max_threads > 0) solvers = std::min<Eigen::Index>(solvers, max_threads);
  const int threads = static_cast<int>(std::min(groups, solvers));
  bool failed = false;
#pragma omp parallel num_threads(threads)
  {
    SolveWorkspace& workspace = *state_->workspaces[static_cast<size_t>(omp_get_thread_num())];
#pragma omp for schedule(static, 1)
    for (Eigen::Index group = 0; group < groups; ++group) {
      const Eigen::Index begin = group * width, end = std::min(columns, begin + width);
      cholmod_dense rhs{};
      rhs.nrow = static_cast<size_t>(size_);
      rhs.ncol = static_cast<size_t>(end - begin);
      rhs.d = static_cast<size_t>(B.outerStride());
      rhs.nzmax = rhs.d * rhs.ncol;
      rhs.x = B.col(begin).data();
      rhs.xtype = CHOLMOD_REAL;
      rhs.dtype = CHOLMOD_DOUBLE;
      if (!cholmod_solve2(CHOLMOD_A, state_->factor, &rhs, nullptr, &workspace.x, nullptr,
                          &workspace.y, &workspace.e, &workspace.common)) {
#pragma omp atomic write
        failed = true;
        continue;
      }
      const auto* solved = static_cast<const double*>(workspace.x->x);
      for (Eigen::Index c = begin; c < end; ++c)
        std::copy_n(solved + (c - begin) * static_cast<Eigen::Index>(workspace.x->d), size_,
                    B.col(c).data());
    }
  }
  if (failed) throw SolverError("sparse Cholesky: solve failed (out of memory?)");
}

std::size_t SparseCholesky::memory_bytes() const {
  std::lock_guard lock(mutex_);
  std::size_t bytes = sizeof(State) + state_->common.memory_inuse;
  for (const auto& workspace : state_->workspaces)
    bytes += sizeof(SolveWorkspace) + workspace->common.memory_inuse;
  return bytes;
}

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& rhs) const {
  Eigen::MatrixXd result = rhs;
  solve_in_place(result);
  return result;
}

}  // namespace lapmesh
