#include "spectrum/sparse_cholesky.h"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <queue>
#include <type_traits>
#include <vector>

#include <immintrin.h>
#include <omp.h>

#include "platform/memory.h"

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

// Columns of a supernode taken together by the gathered products: independent sums, so the
// additions overlap, with few enough registers for 8 right-hand sides.
constexpr int kColumnBlock = 4;

// What parallel_columns solves with: CHOLMOD's supernodal factor itself, read by lapmesh's own
// kernel (no BLAS, so groups of columns are solved on separate threads at once). The right-hand
// sides of a pass are interleaved row by row (work: n x the pass width per thread), so each entry
// of L is read once for up to kSolveWidth columns. A supernode holds columns k1 .. k2 - 1 and
// their rows (the diagonal block's k1 .. k2 - 1 first, then the rows below), its values
// column-major. Forward, per supernode: the small triangular solve of its own rows, then the
// rows below receive one product (their block of L times the supernode's solved rows), summed
// into a contiguous buffer and subtracted from each row once. Backward: the rows below are
// gathered into the buffer once, each column's sum over them is a dot product with a
// contiguous column of L, then the triangular solve of the diagonal block. The scattered
// accesses are one per row of a supernode, not one per entry. Every sum runs in an order fixed
// by the factor alone (over a supernode's columns ascending, or its rows below ascending, then
// the diagonal block), the same for every right-hand side of a pass, so a column comes out the
// same bytes whichever pass width, group and thread solves it. The supernodes' padding zeros
// are read and change nothing (x - 0 y = x).
struct SupernodalSolver {
  const cholmod_factor* factor = nullptr;
  int max_rows_below = 0, max_columns = 0;
  bool fused = false;      // the AVX2 and FMA kernel, else the portable one
  bool tree = false;       // split over the elimination tree, else by columns
  int threads = 1;         // that solve at once (OpenMP's at construction)
  std::vector<int> all;    // 0 .. nsuper - 1
  std::vector<int> iperm;  // matrix row i is factor row iperm[i]
  // 1 / L(j, j): a multiplication where a division would hold up the rows that wait on it.
  std::vector<double> inverse_diagonal;
  // The tree split: the supernodes of each part (ascending) and of the rest; the rest's rows,
  // and per row its index among them (-1 in a part).
  std::vector<int> part_list[2], rest_list, rest_rows, rest_index;
  // One per thread that solves: the work array (n x the widest pass so far) and the buffers
  // (rows below, and a supernode's columns, x the pass width), grown on demand and kept (no fresh
  // pages per solve).
  struct Work {
    ScratchVector<double> y, below, sums, rest_sums;
  };
  mutable std::vector<Work> work;

  std::size_t bytes() const {
    std::size_t bytes = 0;
    for (const auto& w : work)
      bytes += sizeof(double) * (w.y.size() + w.below.size() + w.sums.size() + w.rest_sums.size());
    bytes += sizeof(double) * inverse_diagonal.size();
    bytes += sizeof(int) * (all.size() + iperm.size() + part_list[0].size() + part_list[1].size() +
                            rest_list.size() + rest_rows.size() + rest_index.size());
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

// Parts of the tree-split solve: the project's machines have two cores. Fixed, not the thread
// count, so that the solve's arithmetic (the parts' sums) is the same for any thread count.
constexpr int kTreeParts = 2;
// The split into parts stops refining once the heaviest subtree left is below this fraction of
// a part's share: refining further only moves more columns into the serial rest.
constexpr std::int64_t kFinestSubtreeShare = 8;

// Splits the elimination tree (parent per supernode, -1 at roots; weight = its entries)
// into `parts` parts of whole subtrees and the rest (part -1): subtrees are split at their root,
// heaviest first, and the split that minimises the estimated critical path (the rest, which
// runs serially, plus the largest part) is kept, the subtrees dealt to the parts heaviest first,
// each to the lightest part so far. Deterministic: ties go to the lower supernode and part.
std::vector<int> split_tree(const std::vector<int>& parent, const std::vector<std::int64_t>& weight,
                            int parts) {
  const int n = static_cast<int>(parent.size());
  std::vector<std::int64_t> subtree(weight.begin(), weight.end());
  std::vector<int> child_ptr(static_cast<size_t>(n) + 1, 0), children(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j)
    if (parent[j] >= 0) {
      subtree[parent[j]] += subtree[j];  // parent[j] > j: children come first
      ++child_ptr[parent[j] + 1];
    }
  for (int j = 0; j < n; ++j) child_ptr[j + 1] += child_ptr[j];
  {
    std::vector<int> next(child_ptr.begin(), child_ptr.end() - 1);
    for (int j = 0; j < n; ++j)
      if (parent[j] >= 0) children[next[parent[j]]++] = j;
  }
  using Entry = std::pair<std::int64_t, int>;  // subtree weight, root; heaviest on top
  auto refine = [&](std::int64_t steps, std::vector<int>* rest) {
    std::priority_queue<Entry> candidates;
    std::int64_t in_parts = 0, serial = 0;
    for (int j = 0; j < n; ++j)
      if (parent[j] < 0) candidates.push({subtree[j], j}), in_parts += subtree[j];
    auto estimate = [&]() {
      const std::int64_t largest = candidates.empty() ? 0 : candidates.top().first;
      return serial + std::max(largest, (in_parts + parts - 1) / parts);
    };
    std::int64_t best = estimate(), best_step = 0;
    for (std::int64_t step = 1; step <= steps && !candidates.empty(); ++step) {
      const auto [size, root] = candidates.top();
      if (size * parts * kFinestSubtreeShare < in_parts) break;
      candidates.pop();
      if (rest) rest->push_back(root);
      serial += weight[root];
      in_parts -= weight[root];
      for (int c = child_ptr[root]; c < child_ptr[root + 1]; ++c)
        candidates.push({subtree[children[c]], children[c]});
      if (estimate() < best) best = estimate(), best_step = step;
    }
    std::vector<Entry> chosen;
    for (; !candidates.empty(); candidates.pop()) chosen.push_back(candidates.top());
    return std::make_pair(best_step, chosen);
  };
  std::vector<int> part(static_cast<size_t>(n), -1);
  if (parts <= 1) {
    std::fill(part.begin(), part.end(), 0);
    return part;
  }
  const std::int64_t best_step = refine(n, nullptr).first;
  std::vector<int> rest;
  const std::vector<Entry> chosen = refine(best_step, &rest).second;  // heaviest first
  std::vector<int> root_part(static_cast<size_t>(n), -1);
  std::vector<std::int64_t> load(static_cast<size_t>(parts), 0);
  for (const auto& [size, root] : chosen) {
    const int lightest =
        static_cast<int>(std::min_element(load.begin(), load.end()) - load.begin());
    load[lightest] += size;
    root_part[root] = lightest;
  }
  for (int j = n - 1; j >= 0; --j)  // parents first
    part[j] = root_part[j] >= 0 ? root_part[j] : parent[j] >= 0 ? part[parent[j]] : -1;
  for (const int r : rest) part[r] = -1;
  return part;
}

bool fused_kernel_available() {
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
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
  for (size_t s = 0; s < L.nsuper; ++s) {
    const int k1 = super[s], k2 = super[s + 1], nsrow = pi[s + 1] - pi[s];
    if (nsrow < k2 - k1) throw SolverError("sparse Cholesky: unexpected factor layout");
    for (int j = k1; j < k2; ++j)
      if (rows[pi[s] + j - k1] != j) throw SolverError("sparse Cholesky: unexpected factor layout");
    f.max_rows_below = std::max(f.max_rows_below, nsrow - (k2 - k1));
    f.max_columns = std::max(f.max_columns, k2 - k1);
  }
  f.threads = threads;
  f.work.resize(static_cast<size_t>(std::max(threads, kTreeParts)));
  f.fused = fused_kernel_available();
  const int nsuper = static_cast<int>(L.nsuper);
  f.iperm.resize(L.n);
  for (size_t k = 0; k < L.n; ++k)
    f.iperm[static_cast<size_t>(static_cast<const int*>(L.Perm)[k])] = static_cast<int>(k);
  f.inverse_diagonal.resize(L.n);
  for (int t = 0; t < nsuper; ++t)
    for (int j = super[t]; j < super[t + 1]; ++j)
      f.inverse_diagonal[static_cast<size_t>(j)] =
          1.0 / static_cast<const double*>(
                    L.x)[px[t] + std::int64_t{j - super[t]} * (pi[t + 1] - pi[t]) + (j - super[t])];
  f.all.resize(static_cast<size_t>(nsuper));
  for (int t = 0; t < nsuper; ++t) f.all[static_cast<size_t>(t)] = t;
  f.tree = true;
  {
    std::vector<int> column_super(L.n), parent(static_cast<size_t>(nsuper), -1);
    std::vector<std::int64_t> weight(static_cast<size_t>(nsuper));
    for (int t = 0; t < nsuper; ++t)
      for (int j = super[t]; j < super[t + 1]; ++j) column_super[static_cast<size_t>(j)] = t;
    for (int t = 0; t < nsuper; ++t) {
      const int nscol = super[t + 1] - super[t], nsrow = pi[t + 1] - pi[t];
      if (nsrow > nscol) parent[static_cast<size_t>(t)] = column_super[rows[pi[t] + nscol]];
      weight[static_cast<size_t>(t)] = std::int64_t{nscol} * nsrow;
    }
    const std::vector<int> part = split_tree(parent, weight, kTreeParts);
    f.rest_index.assign(L.n, -1);
    for (int t = 0; t < nsuper; ++t) {
      if (part[static_cast<size_t>(t)] >= 0) {
        f.part_list[part[static_cast<size_t>(t)]].push_back(t);
        continue;
      }
      f.rest_list.push_back(t);
      for (int j = super[t]; j < super[t + 1]; ++j) {
        f.rest_index[static_cast<size_t>(j)] = static_cast<int>(f.rest_rows.size());
        f.rest_rows.push_back(j);
      }
    }
  }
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

namespace portable {
#include "spectrum/supernodal_kernel.inc"
}  // namespace portable

// The same kernel compiled for AVX2 and FMA, run when the CPU has them.
#pragma GCC push_options
#pragma GCC target("avx2,fma")
namespace fused {
#include "spectrum/supernodal_kernel.inc"
}  // namespace fused
#pragma GCC pop_options

// The kernel's runs for a pass width, portable or fused.
using Run = void (*)(const SupernodalSolver&, const int*, std::int64_t, double*, double*, double*);
struct Kernel {
  Run forward, backward;
};
template <int W>
void forward_portable(const SupernodalSolver& f, const int* list, std::int64_t count, double* Y,
                      double* below, double* rest_sums) {
  portable::forward_run<W, Unfused>(f, list, count, Y, below, rest_sums);
}
template <int W>
void backward_portable(const SupernodalSolver& f, const int* list, std::int64_t count, double* Y,
                       double* below, double* sums) {
  portable::backward_run<W, Unfused>(f, list, count, Y, below, sums);
}
template <int W>
__attribute__((target("avx2,fma"))) void forward_fused(const SupernodalSolver& f, const int* list,
                                                       std::int64_t count, double* Y, double* below,
                                                       double* rest_sums) {
  fused::forward_run<W, Fused>(f, list, count, Y, below, rest_sums);
}
template <int W>
__attribute__((target("avx2,fma"))) void backward_fused(const SupernodalSolver& f, const int* list,
                                                        std::int64_t count, double* Y,
                                                        double* below, double* sums) {
  fused::backward_run<W, Fused>(f, list, count, Y, below, sums);
}
template <int W>
Kernel kernel_for(bool fused) {
  return fused ? Kernel{forward_fused<W>, backward_fused<W>}
               : Kernel{forward_portable<W>, backward_portable<W>};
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
    k.forward(f, f.all.data(), std::ssize(f.all), work.y.data(), work.below.data(), nullptr);
    k.backward(f, f.all.data(), std::ssize(f.all), work.y.data(), work.below.data(),
               work.sums.data());
    scatter_rows(perm, B, first, w, work.y.data(), 0, n);
    first += w;
  }
}

// All of B's columns, in passes of up to kSolveWidth columns, each pass split over the
// elimination tree: the parts on up to `threads` threads at once, then the rest on one.
void solve_tree(const SupernodalSolver& f, Eigen::Ref<Eigen::MatrixXd> B, int threads) {
  const auto n = static_cast<std::int64_t>(f.factor->n);
  const int* perm = f.iperm.data();
  const Eigen::Index columns = B.cols();
  const auto width = static_cast<std::size_t>(pass_width(columns));
  grow(f.work[0].y, static_cast<std::size_t>(n) * width);
  for (int p = 0; p < kTreeParts; ++p) {
    auto& work = f.work[static_cast<std::size_t>(p)];
    grow(work.below, static_cast<std::size_t>(f.max_rows_below) * width);
    grow(work.sums, static_cast<std::size_t>(f.max_columns) * width);
    grow(work.rest_sums, f.rest_rows.size() * width);
  }
  double* Y = f.work[0].y.data();
  for (Eigen::Index first = 0; first < columns;) {
    const int w = pass_width(columns - first);
    const Kernel k = kernel(w, f.fused);
#pragma omp parallel num_threads(threads)
    {
#pragma omp for schedule(static)
      for (int part = 0; part < 16; ++part)
        gather_rows(perm, B, first, w, Y, n * part / 16, n * (part + 1) / 16);
#pragma omp for schedule(static, 1)
      for (int p = 0; p < kTreeParts; ++p) {
        auto& work = f.work[static_cast<std::size_t>(p)];
        std::fill_n(work.rest_sums.data(), f.rest_rows.size() * static_cast<std::size_t>(w), 0.0);
        k.forward(f, f.part_list[p].data(), std::ssize(f.part_list[p]), Y, work.below.data(),
                  work.rest_sums.data());
      }
#pragma omp single
      {
        for (std::size_t r = 0; r < f.rest_rows.size(); ++r) {  // the parts' sums, in part order
          double* y = Y + static_cast<std::int64_t>(f.rest_rows[r]) * w;
          for (int p = 0; p < kTreeParts; ++p) {
            const double* sum = f.work[static_cast<std::size_t>(p)].rest_sums.data() + r * w;
            for (int c = 0; c < w; ++c) y[c] -= sum[c];
          }
        }
        k.forward(f, f.rest_list.data(), std::ssize(f.rest_list), Y, f.work[0].below.data(),
                  nullptr);
        k.backward(f, f.rest_list.data(), std::ssize(f.rest_list), Y, f.work[0].below.data(),
                   f.work[0].sums.data());
      }
#pragma omp for schedule(static, 1)
      for (int p = 0; p < kTreeParts; ++p) {
        auto& work = f.work[static_cast<std::size_t>(p)];
        k.backward(f, f.part_list[p].data(), std::ssize(f.part_list[p]), Y, work.below.data(),
                   work.sums.data());
      }
#pragma omp for schedule(static)
      for (int part = 0; part < 16; ++part)
        scatter_rows(perm, B, first, w, Y, n * part / 16, n * (part + 1) / 16);
    }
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
    ordering = CholeskyOrdering::nested_dissection;
  if (ordering == CholeskyOrdering::nested_dissection) {
    // Only METIS. It is seeded by a constant, so the ordering, and the factor, are the same on
    // every run.
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_METIS;
  } else if (ordering == CholeskyOrdering::minimum_degree) {
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_AMD;
  }  // automatic below the threshold: CHOLMOD's default (nmethods 0)
  const double wall0 = wall_seconds(), cpu0 = thread_cpu_seconds();
  state_->factor = cholmod_analyze(&view, &common);
  if (!state_->factor && common.status == CHOLMOD_NOT_INSTALLED) {  // CHOLMOD built without METIS
    common.nmethods = 0;
    common.status = CHOLMOD_OK;
    state_->factor = cholmod_analyze(&view, &common);
  }
  if (!state_->factor) throw SolverError("sparse Cholesky: analysis failed (out of memory?)");
  const double wall1 = wall_seconds(), cpu1 = thread_cpu_seconds();
  stats_.ordering = state_->factor->ordering == CHOLMOD_METIS ? CholeskyOrdering::nested_dissection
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
    if (f.tree) {
      solve_tree(f, B, std::min(solvers, kTreeParts));
      return;
    }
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
  if (!state_->parallel) return kernel != CholeskyKernel::fused;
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
