#include "spectrum/sparse_cholesky.h"

#include <algorithm>
#include <mutex>
#include <stdexcept>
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

namespace {

// A read-only CHOLMOD view of a compressed matrix (CHOLMOD's API is not const-correct); stype -1:
// the lower triangle is read.
cholmod_sparse view_of(const Eigen::SparseMatrix<double>& matrix) {
  cholmod_sparse view{};
  view.nrow = static_cast<size_t>(matrix.rows());
  view.ncol = static_cast<size_t>(matrix.cols());
  view.nzmax = static_cast<size_t>(matrix.nonZeros());
  view.p = const_cast<int*>(matrix.outerIndexPtr());
  view.i = const_cast<int*>(matrix.innerIndexPtr());
  view.x = const_cast<double*>(matrix.valuePtr());
  view.stype = -1;
  view.itype = CHOLMOD_INT;
  view.xtype = CHOLMOD_REAL;
  view.dtype = CHOLMOD_DOUBLE;
  view.sorted = 1;
  view.packed = 1;
  return view;
}

}  // namespace

SparseCholesky::SparseCholesky(const Eigen::SparseMatrix<double>& matrix, CholeskySolves solves,
                               CholeskyForm form)
    : state_(std::make_unique<State>()), size_(matrix.rows()), form_(form) {
  Eigen::SparseMatrix<double> compressed;
  const Eigen::SparseMatrix<double>* source = &matrix;
  if (!matrix.isCompressed()) {
    compressed = matrix;
    compressed.makeCompressed();
    source = &compressed;
  }
  cholmod_sparse view = view_of(*source);
  cholmod_common& common = state_->common;
  if (form == CholeskyForm::indefinite) {
    common.supernodal = CHOLMOD_SIMPLICIAL;
    common.final_ll = 0;
    solves = CholeskySolves::parallel_columns;
  } else {
    common.supernodal = CHOLMOD_SUPERNODAL;
  }
  state_->factor = cholmod_analyze(&view, &common);
  if (!state_->factor) throw SolverError("sparse Cholesky: analysis failed (out of memory?)");
  factorize(*source);
  int solvers = 1;
  if (solves == CholeskySolves::parallel_columns) {
    if (form == CholeskyForm::definite &&
        !cholmod_change_factor(CHOLMOD_REAL, /*to_ll=*/1, /*to_super=*/0, /*to_packed=*/1,
                               /*to_monotonic=*/1, state_->factor, &common))
      throw SolverError("sparse Cholesky: converting the factor failed (out of memory?)");
    solvers = std::max(1, omp_get_max_threads());
  }
  for (int t = 0; t < solvers; ++t)
    state_->workspaces.push_back(std::make_unique<SolveWorkspace>());
}

void SparseCholesky::factorize(const Eigen::SparseMatrix<double>& matrix) {
  cholmod_sparse view = view_of(matrix);
  cholmod_common& common = state_->common;
  cholmod_factorize(&view, state_->factor, &common);
  const bool singular =
      common.status == CHOLMOD_NOT_POSDEF || state_->factor->minor < state_->factor->n;
  if (singular && form_ == CholeskyForm::definite)
    throw NotPositiveDefinite("sparse Cholesky: the matrix is not positive definite");
  if (singular) throw SolverError("sparse Cholesky: the matrix has a zero pivot");
  if (common.status != CHOLMOD_OK) throw SolverError("sparse Cholesky: factorisation failed");
}

void SparseCholesky::refactorize(const Eigen::SparseMatrix<double>& matrix) {
  if (form_ != CholeskyForm::indefinite || !matrix.isCompressed() || matrix.rows() != size_)
    throw std::invalid_argument(
        "sparse Cholesky: refactorize needs a compressed matrix of the "
        "same size and an indefinite factor");
  std::lock_guard<std::mutex> lock(mutex_);
  factorize(matrix);
}

Eigen::Index SparseCholesky::negative_pivots() const {
  if (form_ != CholeskyForm::indefinite)
    throw std::invalid_argument("sparse Cholesky: pivots are counted for indefinite factors only");
  std::lock_guard<std::mutex> lock(mutex_);
  // Simplicial LDL^T: each column starts with its diagonal entry, D's.
  const cholmod_factor& factor = *state_->factor;
  const auto* p = static_cast<const int*>(factor.p);
  const auto* x = static_cast<const double*>(factor.x);
  Eigen::Index negative = 0;
  for (size_t j = 0; j < factor.n; ++j) negative += x[p[j]] < 0 ? 1 : 0;
  return negative;
}

SparseCholesky::~SparseCholesky() = default;

void SparseCholesky::solve_in_place(Eigen::Ref<Eigen::MatrixXd> B, int max_threads) const {
  if (B.rows() != size_)
    throw std::invalid_argument("sparse Cholesky: right-hand side has the wrong size");
  std::lock_guard<std::mutex> lock(mutex_);
  const Eigen::Index columns = B.cols();
  Eigen::Index solvers = static_cast<Eigen::Index>(state_->workspaces.size());
  if (max_threads > 0) solvers = std::min<Eigen::Index>(solvers, max_threads);
  const int groups = static_cast<int>(std::min<Eigen::Index>(columns, solvers));
  if (groups == 0) return;
  bool failed = false;
#pragma omp parallel for num_threads(groups) schedule(static, 1)
  for (int group = 0; group < groups; ++group) {
    const Eigen::Index begin = columns * group / groups, end = columns * (group + 1) / groups;
    SolveWorkspace& workspace = *state_->workspaces[static_cast<size_t>(group)];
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
