#include "spectrum/sparse_cholesky.h"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <optional>
#include <vector>

#include <omp.h>

#include "platform/memory.h"
#include "spectrum/ordering.h"

#include <cholmod.h>

namespace lapmesh {

// The supernodal solve's: CHOLMOD's solve workspace lives in its cholmod_common and in the dense
// buffers it keeps between calls (reused, so no fresh pages per solve).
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

// Right-hand sides per pass of the simplicial solve: one 64-byte line of each row of its work
// array.
constexpr int kSolveWidth = 8;

// The factor as parallel_columns solves it: simplicial L (column by column, rows ascending,
// the diagonal apart), read by lapmesh's own kernel rather than CHOLMOD's. The right-hand sides
// of a pass are interleaved row by row (work: n x the pass width per thread), so each entry of
// L is read once for up to kSolveWidth columns and each update touches one cache line (CHOLMOD's
// simplicial solve keeps the columns apart and takes a few at a time). Every column of B
// goes through the same operations in the same order whichever pass, group and thread it is
// solved in (forward: a row's updates in ascending column order, then the division by the
// diagonal; backward: descending), so a solve gives the same bytes for any thread count.
struct SimplicialFactor {
  Eigen::Index n = 0;
  std::vector<int> perm;                // factor row k is matrix row perm[k]
  ScratchVector<double> diag;           // L(k, k)
  ScratchVector<std::int64_t> col_ptr;  // column j's off-diagonal non-zeros: [col_ptr[j] ..)
  ScratchVector<int> row;
  ScratchVector<double> value;
  // One per thread that solves, n x (the widest pass so far), grown on demand and kept (no fresh
  // pages per solve).
  mutable std::vector<ScratchVector<double>> work;

  std::size_t bytes() const {
    std::size_t bytes = sizeof(int) * (perm.size() + row.size()) +
                        sizeof(std::int64_t) * col_ptr.size() +
                        sizeof(double) * (diag.size() + value.size());
    for (const auto& w : work) bytes += sizeof(double) * w.size();
    return bytes;
  }
};

namespace {

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Column j of CHOLMOD's supernodal factor, for j = 0, 1, ..: supernode s (columns k1 .. k2 - 1)
// holds rows s_rows[j - k1 ..] of column j, the diagonal first, and their values.
template <class Visit>
void for_each_column(const cholmod_factor& L, Visit&& visit) {
  const auto* super = static_cast<const int*>(L.super);
  const auto* pi = static_cast<const int*>(L.pi);
  const auto* px = static_cast<const int*>(L.px);
  const auto* rows = static_cast<const int*>(L.s);
  const auto* x = static_cast<const double*>(L.x);
  for (size_t s = 0; s < L.nsuper; ++s) {
    const int k1 = super[s], k2 = super[s + 1], nsrow = pi[s + 1] - pi[s];
    for (int j = k1; j < k2; ++j) {
      const int offset = j - k1;
      visit(j, rows + pi[s] + offset,
            x + px[s] + static_cast<std::int64_t>(offset) * nsrow + offset, nsrow - offset);
    }
  }
}

// The simplicial form of a supernodal LL^T factor, for `threads` threads. The supernodes'
// padding (explicit zeros, a quarter of the entries on the 139k-vertex bunny) is left out:
// subtracting 0 y changes nothing.
SimplicialFactor make_simplicial(const cholmod_factor& L, int threads) {
  SimplicialFactor f;
  const int n = static_cast<int>(L.n);
  f.n = n;
  f.perm.assign(static_cast<const int*>(L.Perm), static_cast<const int*>(L.Perm) + n);
  f.col_ptr.assign(static_cast<size_t>(n) + 1, 0);
  bool sorted = true;
  for_each_column(L, [&](int j, const int* rows, const double* values, int count) {
    if (rows[0] != j) sorted = false;
    for (int e = 1; e < count; ++e) {
      if (rows[e] <= rows[e - 1]) sorted = false;
      if (values[e] != 0.0) ++f.col_ptr[j + 1];
    }
  });
  if (!sorted) throw SolverError("sparse Cholesky: unexpected factor layout");
  for (int j = 0; j < n; ++j) f.col_ptr[j + 1] += f.col_ptr[j];
  f.diag.resize(static_cast<size_t>(n));
  f.row.resize(static_cast<size_t>(f.col_ptr[n]));
  f.value.resize(static_cast<size_t>(f.col_ptr[n]));
  for_each_column(L, [&](int j, const int* rows, const double* values, int count) {
    f.diag[j] = values[0];
    std::int64_t at = f.col_ptr[j];
    for (int e = 1; e < count; ++e)
      if (values[e] != 0.0) {
        f.row[at] = rows[e];
        f.value[at++] = values[e];
      }
  });
  f.work.resize(static_cast<size_t>(threads));
  return f;
}

// B's columns [first, first + W) <- A^-1 of them, in the work array Y (n x W).
template <int W>
void simplicial_solve(const SimplicialFactor& f, Eigen::Ref<Eigen::MatrixXd> B, Eigen::Index first,
                      double* Y) {
  const std::int64_t n = f.n;
  for (std::int64_t k = 0; k < n; ++k)
    for (int w = 0; w < W; ++w) Y[k * W + w] = B(f.perm[k], first + w);
  for (std::int64_t j = 0; j < n; ++j) {  // L y = b, column by column
    double* y = Y + j * W;
    const double d = f.diag[j];
    for (int w = 0; w < W; ++w) y[w] /= d;
    for (std::int64_t e = f.col_ptr[j]; e < f.col_ptr[j + 1]; ++e) {
      double* target = Y + static_cast<std::int64_t>(f.row[e]) * W;
      const double v = f.value[e];
      for (int w = 0; w < W; ++w) target[w] -= v * y[w];
    }
  }
  for (std::int64_t j = n; j-- > 0;) {  // L^T x = y, row by row of L^T
    double* x = Y + j * W;
    double acc[W];
    for (int w = 0; w < W; ++w) acc[w] = x[w];
    for (std::int64_t e = f.col_ptr[j + 1]; e-- > f.col_ptr[j];) {
      const double* source = Y + static_cast<std::int64_t>(f.row[e]) * W;
      const double v = f.value[e];
      for (int w = 0; w < W; ++w) acc[w] -= v * source[w];
    }
    const double d = f.diag[j];
    for (int w = 0; w < W; ++w) x[w] = acc[w] / d;
  }
  for (std::int64_t k = 0; k < n; ++k)
    for (int w = 0; w < W; ++w) B(f.perm[k], first + w) = Y[k * W + w];
}

// B's columns [first, last) in passes of up to kSolveWidth columns, in the work array Y.
void simplicial_solve(const SimplicialFactor& f, Eigen::Ref<Eigen::MatrixXd> B, Eigen::Index first,
                      Eigen::Index last, double* Y) {
  while (first < last) {
    const Eigen::Index left = last - first;
    if (left >= 8) {
      simplicial_solve<8>(f, B, first, Y);
      first += 8;
    } else if (left >= 4) {
      simplicial_solve<4>(f, B, first, Y);
      first += 4;
    } else if (left >= 2) {
      simplicial_solve<2>(f, B, first, Y);
      first += 2;
    } else {
      simplicial_solve<1>(f, B, first, Y);
      first += 1;
    }
  }
}

}  // namespace

struct SparseCholesky::State {
  cholmod_common common;
  cholmod_factor* factor = nullptr;  // supernodal only: parallel_columns keeps `simplicial`
  std::unique_ptr<SimplicialFactor> simplicial;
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
  if (ordering == CholeskyOrdering::automatic && size_ >= kNestedDissectionVertices)
    ordering = CholeskyOrdering::split_nested_dissection;
  const double wall0 = wall_seconds(), cpu0 = thread_cpu_seconds();
  // Every ordering but AMD alone may call METIS (CHOLMOD's default does when AMD's factor is
  // dense): on this thread's own random stream, the process's signal handlers kept.
  std::optional<MetisSignalGuard> signals;
  std::optional<MetisRandomStream> stream;
  if (ordering != CholeskyOrdering::minimum_degree) {
    signals.emplace();
    stream.emplace();
  }
  std::vector<int> permutation;
  if (ordering == CholeskyOrdering::split_nested_dissection) {
    permutation = split_nested_dissection(static_cast<int>(size_), source->outerIndexPtr(),
                                          source->innerIndexPtr());
    stats_.ordering_seconds = wall_seconds() - wall0;
    if (permutation.empty()) ordering = CholeskyOrdering::nested_dissection;  // CHOLMOD decides
  }
  if (!permutation.empty()) {
    // CHOLMOD still postorders it (Common->postorder), as it does METIS's own.
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_GIVEN;
  } else if (ordering == CholeskyOrdering::nested_dissection) {
    // Only METIS. It is seeded by a constant, so the ordering, and the factor, are the same on
    // every run.
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_METIS;
  } else if (ordering == CholeskyOrdering::minimum_degree) {
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_AMD;
  }  // automatic below the threshold: CHOLMOD's default (nmethods 0)
  state_->factor = cholmod_analyze_p(&view, permutation.empty() ? nullptr : permutation.data(),
                                     nullptr, 0, &common);
  if (!state_->factor && common.status == CHOLMOD_NOT_INSTALLED) {  // CHOLMOD built without METIS
    common.nmethods = 0;
    common.status = CHOLMOD_OK;
    state_->factor = cholmod_analyze(&view, &common);
  }
  stream.reset();
  signals.reset();
  if (!state_->factor) throw SolverError("sparse Cholesky: analysis failed (out of memory?)");
  const double wall1 = wall_seconds(), cpu1 = thread_cpu_seconds();
  stats_.ordering =
      state_->factor->ordering == CHOLMOD_GIVEN   ? CholeskyOrdering::split_nested_dissection
      : state_->factor->ordering == CHOLMOD_METIS ? CholeskyOrdering::nested_dissection
                                                  : CholeskyOrdering::minimum_degree;
  stats_.factor_nonzeros = common.lnz;
  stats_.flops = common.fl;
  stats_.analysis_seconds = wall1 - wall0;
  stats_.analysis_cpu_seconds = cpu1 - cpu0;
  cholmod_factorize(&view, state_->factor, &common);
  stats_.factorization_seconds = wall_seconds() - wall1;
  stats_.factorization_cpu_seconds = thread_cpu_seconds() - cpu1;
  if (common.status == CHOLMOD_NOT_POSDEF || state_->factor->minor < state_->factor->n)
    throw NotPositiveDefinite("sparse Cholesky: the matrix is not positive definite");
  if (common.status != CHOLMOD_OK) throw SolverError("sparse Cholesky: factorisation failed");
  if (solves == CholeskySolves::parallel_columns) {
    state_->simplicial = std::make_unique<SimplicialFactor>(
        make_simplicial(*state_->factor, std::max(1, omp_get_max_threads())));
    cholmod_free_factor(&state_->factor, &common);
  } else {
    state_->workspaces.push_back(std::make_unique<SolveWorkspace>());
  }
}

SparseCholesky::~SparseCholesky() = default;

void SparseCholesky::solve_in_place(Eigen::Ref<Eigen::MatrixXd> B, int max_threads) const {
  if (B.rows() != size_)
    throw std::invalid_argument("sparse Cholesky: right-hand side has the wrong size");
  std::lock_guard<std::mutex> lock(mutex_);
  const Eigen::Index columns = B.cols();
  if (state_->simplicial) {
    const SimplicialFactor& f = *state_->simplicial;
    Eigen::Index solvers = static_cast<Eigen::Index>(f.work.size());
    if (max_threads > 0) solvers = std::min<Eigen::Index>(solvers, max_threads);
    const int groups = static_cast<int>(std::min<Eigen::Index>(columns, solvers));
#pragma omp parallel for num_threads(std::max(groups, 1)) schedule(static, 1)
    for (int group = 0; group < groups; ++group) {
      const Eigen::Index begin = columns * group / groups, end = columns * (group + 1) / groups;
      auto& work = f.work[static_cast<size_t>(group)];
      const auto need =
          static_cast<size_t>(size_ * std::min<Eigen::Index>(end - begin, kSolveWidth));
      if (work.size() < need) work.resize(need);
      simplicial_solve(f, B, begin, end, work.data());
    }
    return;
  }
  SolveWorkspace& workspace = *state_->workspaces.front();
  cholmod_dense rhs{};
  rhs.nrow = static_cast<size_t>(size_);
  rhs.ncol = static_cast<size_t>(columns);
  rhs.d = static_cast<size_t>(B.outerStride());
  rhs.nzmax = rhs.d * rhs.ncol;
  rhs.x = B.data();
  rhs.xtype = CHOLMOD_REAL;
  rhs.dtype = CHOLMOD_DOUBLE;
  if (columns == 0) return;
  if (!cholmod_solve2(CHOLMOD_A, state_->factor, &rhs, nullptr, &workspace.x, nullptr, &workspace.y,
                      &workspace.e, &workspace.common))
    throw SolverError("sparse Cholesky: solve failed (out of memory?)");
  const auto* solved = static_cast<const double*>(workspace.x->x);
  for (Eigen::Index c = 0; c < columns; ++c)
    std::copy_n(solved + c * static_cast<Eigen::Index>(workspace.x->d), size_, B.col(c).data());
}

std::size_t SparseCholesky::memory_bytes() const {
  std::lock_guard lock(mutex_);
  std::size_t bytes = sizeof(State) + state_->common.memory_inuse;
  if (state_->simplicial) bytes += sizeof(SimplicialFactor) + state_->simplicial->bytes();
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
