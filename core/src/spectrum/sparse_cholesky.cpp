#include "spectrum/sparse_cholesky.h"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <optional>
#include <type_traits>
#include <vector>

#include <omp.h>

// The AVX2/FMA copy of the solve kernel: x86-64 only (elsewhere the portable one runs).
#if defined(__x86_64__)
#define LAPMESH_FUSED_KERNEL 1
#include <immintrin.h>
#endif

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

// Right-hand sides per pass of the parallel solve: one 64-byte line of each row of its work
// array.
constexpr int kSolveWidth = 8;

// Columns of a supernode taken together where one row of Y is updated for several: its
// diagonal block's blocks, and the forward product for its rows below.
constexpr int kColumnBlock = 4;

// What parallel_columns solves with: CHOLMOD's supernodal factor itself (no copy), read by
// lapmesh's own kernel (no BLAS, so groups of columns are solved on separate threads at once).
// The right-hand sides of a pass are interleaved row by row (work: n x the pass width per
// thread), so each entry of L is read once for up to kSolveWidth columns. A supernode holds
// columns k1 .. k2 - 1 and their rows (the diagonal block's k1 .. k2 - 1 first, then the rows
// below), its values column-major, padding zeros included (x - 0 y = x).
//  - Forward, per supernode: the triangular solve of its diagonal block, then one product for
//    its rows below (their block of L times the supernode's solved rows), summed into a
//    contiguous buffer and subtracted from each row of Y once.
//  - Backward: the rows below are gathered into the buffer once, each column's sum over them is
//    a dot product with a contiguous column of L, then the diagonal block is solved, its blocks
//    of kColumnBlock columns from the last.
// The scattered accesses to Y are one per row of a supernode, not one per entry. Every sum runs
// in an order fixed by the factor alone, the same for every right-hand side of a pass, so a
// column comes out the same bytes whichever pass width, group and thread solves it (the kernels
// group columns or rows by the width only where that leaves each sum's order as it is).
struct SupernodalSolver {
  const cholmod_factor* factor = nullptr;
  int max_rows_below = 0, max_columns = 0;
  bool fused = false;      // the AVX2 and FMA kernel, else the portable one
  int threads = 1;         // that solve at once (OpenMP's at construction)
  std::vector<int> iperm;  // matrix row i is factor row iperm[i]
  // 1 / L(j, j): a multiplication where a division would hold up the rows that wait on it.
  std::vector<double> inverse_diagonal;
  struct Work {
    ScratchVector<double> y, below, sums;
  };
  mutable std::vector<Work> work;

  std::size_t bytes() const {
    std::size_t bytes = 0;
    for (const auto& w : work)
      bytes += sizeof(double) * (w.y.size() + w.below.size() + w.sums.size());
    bytes += sizeof(double) * inverse_diagonal.size();
    bytes += sizeof(int) * iperm.size();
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

bool fused_kernel_available() {
#ifdef LAPMESH_FUSED_KERNEL
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

// The solver over CHOLMOD's supernodal LL^T factor, for `threads` threads; checks the layout
// the kernel relies on (each supernode's own rows first, in order).
SupernodalSolver make_solver(const cholmod_factor& L, int threads) {
  if (!L.is_super || !L.is_ll || L.xtype != CHOLMOD_REAL || L.itype != CHOLMOD_INT)
    throw SolverError("sparse Cholesky: unexpected factor layout");
  SupernodalSolver f;
  f.factor = &L;
  const auto* super = static_cast<const int*>(L.super);
  const auto* pi = static_cast<const int*>(L.pi);
  const auto* px = static_cast<const int*>(L.px);
  const auto* rows = static_cast<const int*>(L.s);
  const auto* x = static_cast<const double*>(L.x);
  const auto* perm = static_cast<const int*>(L.Perm);
  f.iperm.resize(L.n);
  for (size_t k = 0; k < L.n; ++k) f.iperm[static_cast<size_t>(perm[k])] = static_cast<int>(k);
  f.inverse_diagonal.resize(L.n);
  for (size_t s = 0; s < L.nsuper; ++s) {
    const int k1 = super[s], k2 = super[s + 1], nsrow = pi[s + 1] - pi[s];
    if (nsrow < k2 - k1) throw SolverError("sparse Cholesky: unexpected factor layout");
    for (int j = k1; j < k2; ++j)
      if (rows[pi[s] + j - k1] != j) throw SolverError("sparse Cholesky: unexpected factor layout");
    f.max_rows_below = std::max(f.max_rows_below, nsrow - (k2 - k1));
    f.max_columns = std::max(f.max_columns, k2 - k1);
    for (int j = k1; j < k2; ++j)
      f.inverse_diagonal[static_cast<size_t>(j)] =
          1.0 / x[px[s] + std::int64_t{j - k1} * nsrow + (j - k1)];
  }
  f.threads = threads;
  f.work.resize(static_cast<size_t>(threads));
  f.fused = fused_kernel_available();
  return f;
}

using v2d = double __attribute__((vector_size(16)));
using v4d = double __attribute__((vector_size(32)));

// The two ways to compute t + a x and t - a x: rounded product then sum, or fused (one rounding).
// A solve uses one of them for every column, so either is the same bytes on any grouping.
struct Unfused {
  static constexpr bool wide = false;
  template <class C>
  static C madd(C t, double a, C x) {
    return t + a * x;
  }
  template <class C>
  static C nmadd(C t, double a, C x) {
    return t - a * x;
  }
};

namespace portable {
#include "spectrum/supernodal_kernel.inc"
}  // namespace portable

#ifdef LAPMESH_FUSED_KERNEL
// The CPU's fused multiply-add, in AVX registers for 4 and 8 right-hand sides.
struct Fused {
  static constexpr bool wide = true;
  __attribute__((target("avx2,fma"))) static double madd(double t, double a, double x) {
    return __builtin_fma(a, x, t);
  }
  __attribute__((target("avx2,fma"))) static double nmadd(double t, double a, double x) {
    return __builtin_fma(-a, x, t);
  }
  __attribute__((target("avx2,fma"))) static v2d madd(v2d t, double a, v2d x) {
    return _mm_fmadd_pd(_mm_set1_pd(a), x, t);
  }
  __attribute__((target("avx2,fma"))) static v2d nmadd(v2d t, double a, v2d x) {
    return _mm_fnmadd_pd(_mm_set1_pd(a), x, t);
  }
  __attribute__((target("avx2,fma"))) static v4d madd(v4d t, double a, v4d x) {
    return _mm256_fmadd_pd(_mm256_set1_pd(a), x, t);
  }
  __attribute__((target("avx2,fma"))) static v4d nmadd(v4d t, double a, v4d x) {
    return _mm256_fnmadd_pd(_mm256_set1_pd(a), x, t);
  }
};

// The same kernel compiled for AVX2 and FMA, run when the CPU has them.
#pragma GCC push_options
#pragma GCC target("avx2,fma")
namespace fused {
#include "spectrum/supernodal_kernel.inc"
}  // namespace fused
#pragma GCC pop_options
#endif

// The kernel's passes for a width, portable or fused.
using Forward = void (*)(const SupernodalSolver&, double*, double*);
using Backward = void (*)(const SupernodalSolver&, double*, double*, double*);
struct Kernel {
  Forward forward;
  Backward backward;
};
template <int W>
void forward_portable(const SupernodalSolver& f, double* Y, double* below) {
  portable::forward_run<W, Unfused>(f, Y, below);
}
template <int W>
void backward_portable(const SupernodalSolver& f, double* Y, double* below, double* sums) {
  portable::backward_run<W, Unfused>(f, Y, below, sums);
}
#ifdef LAPMESH_FUSED_KERNEL
template <int W>
__attribute__((target("avx2,fma"))) void forward_fused(const SupernodalSolver& f, double* Y,
                                                       double* below) {
  fused::forward_run<W, Fused>(f, Y, below);
}
template <int W>
__attribute__((target("avx2,fma"))) void backward_fused(const SupernodalSolver& f, double* Y,
                                                        double* below, double* sums) {
  fused::backward_run<W, Fused>(f, Y, below, sums);
}
#endif
template <int W>
Kernel kernel_for([[maybe_unused]] bool fused) {
#ifdef LAPMESH_FUSED_KERNEL
  if (fused) return Kernel{forward_fused<W>, backward_fused<W>};
#endif
  return Kernel{forward_portable<W>, backward_portable<W>};
}
// The widest pass for `left` columns: 8, 4, 2 or 1.
int pass_width(Eigen::Index left) { return left >= 8 ? 8 : left >= 4 ? 4 : left >= 2 ? 2 : 1; }
Kernel kernel(int width, bool fused) {
  switch (width) {
    case 8:
      return kernel_for<8>(fused);
    case 4:
      return kernel_for<4>(fused);
    case 2:
      return kernel_for<2>(fused);
    default:
      return kernel_for<1>(fused);
  }
}

void grow(ScratchVector<double>& v, std::size_t size) {
  if (v.size() < size) v.resize(size);
}

// B's rows [i0, i1) of columns [first, first + width) -> Y (n x width, factor row iperm[i]), and
// back. B's columns are read in order (one row of Y per row of B).
void gather_rows(const int* iperm, const Eigen::Ref<Eigen::MatrixXd>& B, Eigen::Index first,
                 int width, double* Y, std::int64_t i0, std::int64_t i1) {
  for (std::int64_t i = i0; i < i1; ++i)
    for (int w = 0; w < width; ++w) Y[std::int64_t{iperm[i]} * width + w] = B(i, first + w);
}
void scatter_rows(const int* iperm, Eigen::Ref<Eigen::MatrixXd> B, Eigen::Index first, int width,
                  const double* Y, std::int64_t i0, std::int64_t i1) {
  for (std::int64_t i = i0; i < i1; ++i)
    for (int w = 0; w < width; ++w) B(i, first + w) = Y[std::int64_t{iperm[i]} * width + w];
}

// B's columns [first, last) in passes of up to kSolveWidth columns, on this thread, with its work.
void solve_columns(const SupernodalSolver& f, Eigen::Ref<Eigen::MatrixXd> B, Eigen::Index first,
                   Eigen::Index last, SupernodalSolver::Work& work) {
  const auto n = static_cast<std::int64_t>(f.factor->n);
  const int* perm = f.iperm.data();
  const auto width = static_cast<std::size_t>(pass_width(last - first));
  grow(work.y, static_cast<std::size_t>(n) * width);
  grow(work.below, static_cast<std::size_t>(f.max_rows_below) * width);
  grow(work.sums, static_cast<std::size_t>(f.max_columns) * width);
  while (first < last) {
    const int w = pass_width(last - first);
    const Kernel k = kernel(w, f.fused);
    gather_rows(perm, B, first, w, work.y.data(), 0, n);
    k.forward(f, work.y.data(), work.below.data());
    k.backward(f, work.y.data(), work.below.data(), work.sums.data());
    scatter_rows(perm, B, first, w, work.y.data(), 0, n);
    first += w;
  }
}

}  // namespace

struct SparseCholesky::State {
  cholmod_common common;
  cholmod_factor* factor = nullptr;
  std::unique_ptr<SupernodalSolver> parallel;  // parallel_columns: lapmesh's kernel on `factor`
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
    state_->parallel = std::make_unique<SupernodalSolver>(
        make_solver(*state_->factor, std::max(1, omp_get_max_threads())));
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
  if (state_->parallel) {
    const SupernodalSolver& f = *state_->parallel;
    int solvers = f.threads;
    if (max_threads > 0) solvers = std::min(solvers, max_threads);
    if (columns == 0) return;
    const int groups = static_cast<int>(std::min<Eigen::Index>(columns, solvers));
#pragma omp parallel for num_threads(std::max(groups, 1)) schedule(static, 1)
    for (int group = 0; group < groups; ++group) {
      const Eigen::Index begin = columns * group / groups, end = columns * (group + 1) / groups;
      solve_columns(f, B, begin, end, f.work[static_cast<size_t>(group)]);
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

bool SparseCholesky::use_kernel(CholeskyKernel kernel) {
  std::lock_guard lock(mutex_);
  if (!state_->parallel) return kernel == CholeskyKernel::automatic;
  const bool available = fused_kernel_available();
  if (kernel == CholeskyKernel::fused && !available) return false;
  state_->parallel->fused =
      kernel == CholeskyKernel::fused || (kernel == CholeskyKernel::automatic && available);
  return true;
}

std::size_t SparseCholesky::memory_bytes() const {
  std::lock_guard lock(mutex_);
  std::size_t bytes = sizeof(State) + state_->common.memory_inuse;
  if (state_->parallel) bytes += sizeof(SupernodalSolver) + state_->parallel->bytes();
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
