#include "spectrum/sparse_cholesky.h"

#include <algorithm>
#include <cstdint>
#include <mutex>
#include <queue>
#include <utility>
#include <vector>

#include <omp.h>

#include "platform/memory.h"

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

// The simplicial factor as the tree-parallel solve (parallel_columns) reads it. L(i, j) != 0 only
// for i an ancestor of j in the elimination tree, so the columns are split into kTreeParts parts,
// each a union of whole subtrees, and the rest, the ancestors of those subtrees. L y = b: the
// parts' columns are independent, so they run on separate threads at once, column by column
// (scatter form), each keeping its sums for the rest's rows apart; then the rest runs serially,
// row by row (gather form, from a row-wise copy of its own columns' entries), adding the parts'
// sums in part order. L^T x = y: the rest first, then the parts, each column gathering from the
// rows below it in descending order. The right-hand sides are interleaved row by row, so each
// entry of the factor is read once for up to kSolveWidth columns, and with the two parts each
// core streams half the factor (CHOLMOD's solve streamed all of it for each column group).
// The split depends on the factor only and every value goes through the same operations in the
// same order whichever thread runs a part, so a solve gives the same bytes on every run and for
// any thread count.
// Right-hand sides per pass of the tree-parallel solve: one 64-byte line of each row of the
// work array.
constexpr int kSolveWidth = 8;

struct TreeFactor {
  Eigen::Index n = 0;
  std::vector<int> perm;       // factor row k is matrix row perm[k]
  ScratchVector<double> diag;  // L(k, k)
  // The parts' columns: their non-zero off-diagonal entries, rows ascending: first those in the
  // same part, up to col_cross[j], then those in the rest's rows.
  ScratchVector<std::int64_t> col_ptr, col_cross;
  ScratchVector<int> col_row;
  ScratchVector<double> col_value;
  std::vector<int> part_ptr, part_cols;  // part p's columns: part_cols[part_ptr[p] ..), ascending
  // The rest's rows, ascending, and their entries in the rest's columns, columns ascending.
  std::vector<int> rest_rows;
  ScratchVector<int> rest_index;  // per row: its index among rest_rows (-1 in a part)
  std::vector<std::int64_t> rest_ptr;
  ScratchVector<int> rest_col;
  ScratchVector<double> rest_value;
  // n x kSolveWidth right-hand sides, row by row; per part, its sums for the rest's rows.
  mutable ScratchVector<double> work, part_sums;

  std::size_t bytes() const {
    return sizeof(int) * (perm.size() + col_row.size() + part_ptr.size() + part_cols.size() +
                          rest_rows.size() + rest_index.size() + rest_col.size()) +
           sizeof(std::int64_t) * (col_ptr.size() + col_cross.size() + rest_ptr.size()) +
           sizeof(double) * (diag.size() + col_value.size() + rest_value.size() + work.size() +
                             part_sums.size());
  }
};

namespace {

// Parts of the tree-parallel solve: the project's machines have two cores. Fixed, not the thread
// count, so that the solve's arithmetic (the parts' sums) is the same for any thread count.
constexpr int kTreeParts = 2;
// The split into parts stops refining once the heaviest subtree left is below this fraction of
// a part's share: refining further only moves more columns into the serial rest.
constexpr std::int64_t kFinestSubtreeShare = 8;

// Splits the elimination tree (parent per column, -1 at roots; weight = a column's entries)
// into `parts` parts of whole subtrees and the rest (part -1): subtrees are split at their root,
// heaviest first, and the split that minimises the estimated critical path (the rest, which
// runs serially, plus the largest part) is kept, the subtrees dealt to the parts heaviest first,
// each to the lightest part so far. Deterministic: ties go to the lower column and part.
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

// The factor's columns one by one from CHOLMOD's supernodal form: column j of supernode s
// (columns k1 ..) holds rows s_rows[j - k1 ..] (the diagonal first) and their values.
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

}  // namespace

// Builds the tree-parallel form of a supernodal LL^T factor. The supernodes' padding (explicit
// zeros, about a quarter of the entries on meshes) is left out: subtracting 0 y changes nothing.
TreeFactor make_tree_factor(const cholmod_factor& L) {
  TreeFactor f;
  const int n = static_cast<int>(L.n);
  f.n = n;
  f.perm.assign(static_cast<const int*>(L.Perm), static_cast<const int*>(L.Perm) + n);
  std::vector<int> parent(static_cast<size_t>(n), -1);
  std::vector<std::int64_t> weight(static_cast<size_t>(n));  // non-zero entries per column
  bool sorted = true;
  for_each_column(L, [&](int j, const int* rows, const double* values, int count) {
    weight[j] = 1;
    if (rows[0] != j) sorted = false;
    for (int e = 1; e < count; ++e) {
      if (rows[e] <= rows[e - 1]) sorted = false;
      if (values[e] != 0.0) ++weight[j];
    }
    if (count > 1) parent[j] = rows[1];  // from the full pattern, whose closure defines the tree
  });
  if (!sorted) throw SolverError("sparse Cholesky: unexpected factor layout");
  std::vector<int> part = split_tree(parent, weight, kTreeParts);
  int parts = kTreeParts;
  // Every entry L(i, j) must lie in j's part or in the rest's rows: true of a Cholesky factor's
  // pattern, checked, with one part as the fallback.
  bool split_holds = true;
  for_each_column(L, [&](int j, const int* rows, const double*, int count) {
    for (int e = 1; e < count; ++e)
      if (part[rows[e]] >= 0 && part[rows[e]] != part[j]) split_holds = false;
  });
  if (!split_holds) {
    parts = 1;
    std::fill(part.begin(), part.end(), 0);
  }
  f.part_ptr.assign(static_cast<size_t>(parts) + 1, 0);
  f.rest_index.assign(static_cast<size_t>(n), -1);
  for (int j = 0; j < n; ++j) {
    if (part[j] >= 0) {
      ++f.part_ptr[part[j] + 1];
    } else {
      f.rest_index[j] = static_cast<int>(f.rest_rows.size());
      f.rest_rows.push_back(j);
    }
  }
  for (int p = 0; p < parts; ++p) f.part_ptr[p + 1] += f.part_ptr[p];
  f.part_cols.resize(static_cast<size_t>(f.part_ptr[parts]));
  {
    std::vector<int> next(f.part_ptr.begin(), f.part_ptr.end() - 1);
    for (int j = 0; j < n; ++j)
      if (part[j] >= 0) f.part_cols[next[part[j]]++] = j;
  }
  // Entries per part column, and per rest row from the rest's columns.
  f.col_ptr.assign(static_cast<size_t>(n) + 1, 0);
  f.rest_ptr.assign(f.rest_rows.size() + 1, 0);
  for_each_column(L, [&](int j, const int* rows, const double* values, int count) {
    for (int e = 1; e < count; ++e) {
      if (values[e] == 0.0) continue;
      if (part[j] >= 0)
        ++f.col_ptr[j + 1];
      else
        ++f.rest_ptr[f.rest_index[rows[e]] + 1];
    }
  });
  for (int j = 0; j < n; ++j) f.col_ptr[j + 1] += f.col_ptr[j];
  for (size_t r = 0; r < f.rest_rows.size(); ++r) f.rest_ptr[r + 1] += f.rest_ptr[r];
  f.diag.resize(static_cast<size_t>(n));
  f.col_cross.resize(static_cast<size_t>(n));
  f.col_row.resize(static_cast<size_t>(f.col_ptr[n]));
  f.col_value.resize(static_cast<size_t>(f.col_ptr[n]));
  f.rest_col.resize(static_cast<size_t>(f.rest_ptr.back()));
  f.rest_value.resize(static_cast<size_t>(f.rest_ptr.back()));
  std::vector<std::int64_t> rest_next(f.rest_ptr.begin(), f.rest_ptr.end() - 1);
  for_each_column(L, [&](int j, const int* rows, const double* values, int count) {
    f.diag[j] = values[0];
    std::int64_t at = f.col_ptr[j];
    f.col_cross[j] = at;
    for (int e = 1; e < count; ++e) {
      if (values[e] == 0.0) continue;
      const int i = rows[e];
      if (part[j] >= 0) {
        f.col_row[at] = i;
        f.col_value[at++] = values[e];
        if (part[i] >= 0) f.col_cross[j] = at;  // rows ascending: the part's rows come first
      } else {  // columns visited in ascending order: each rest row's entries come out sorted
        const int r = f.rest_index[i];
        f.rest_col[rest_next[r]] = j;
        f.rest_value[rest_next[r]++] = values[e];
      }
    }
  });
  f.work.resize(static_cast<size_t>(n) * kSolveWidth);
  f.part_sums.resize(static_cast<size_t>(parts) * f.rest_rows.size() * kSolveWidth);
  return f;
}

namespace {

// L y = b on part p's columns; its sums for the rest's rows go to its part_sums.
template <int W>
void forward_part(const TreeFactor& f, int p, double* Y, double* part_sums) {
  double* sums = part_sums + static_cast<std::int64_t>(p) * f.rest_rows.size() * W;
  std::fill(sums, sums + f.rest_rows.size() * W, 0.0);
  for (int c = f.part_ptr[p]; c < f.part_ptr[p + 1]; ++c) {
    const int j = f.part_cols[c];
    double* y = Y + static_cast<std::int64_t>(j) * W;
    const double d = f.diag[j];
    for (int w = 0; w < W; ++w) y[w] /= d;
    std::int64_t e = f.col_ptr[j];
    for (; e < f.col_cross[j]; ++e) {
      double* target = Y + static_cast<std::int64_t>(f.col_row[e]) * W;
      const double v = f.col_value[e];
      for (int w = 0; w < W; ++w) target[w] -= v * y[w];
    }
    for (; e < f.col_ptr[j + 1]; ++e) {
      double* target = sums + static_cast<std::int64_t>(f.rest_index[f.col_row[e]]) * W;
      const double v = f.col_value[e];
      for (int w = 0; w < W; ++w) target[w] += v * y[w];
    }
  }
}

// L y = b on the rest's rows, after the parts.
template <int W>
void forward_rest(const TreeFactor& f, double* Y, const double* part_sums) {
  const int parts = static_cast<int>(f.part_ptr.size()) - 1;
  const std::int64_t rest = static_cast<std::int64_t>(f.rest_rows.size());
  for (std::int64_t r = 0; r < rest; ++r) {
    const int i = f.rest_rows[r];
    double* y = Y + static_cast<std::int64_t>(i) * W;
    double acc[W];
    for (int w = 0; w < W; ++w) acc[w] = y[w];
    for (int p = 0; p < parts; ++p) {
      const double* sum = part_sums + (p * rest + r) * W;
      for (int w = 0; w < W; ++w) acc[w] -= sum[w];
    }
    for (std::int64_t e = f.rest_ptr[r]; e < f.rest_ptr[r + 1]; ++e) {
      const double* source = Y + static_cast<std::int64_t>(f.rest_col[e]) * W;
      const double v = f.rest_value[e];
      for (int w = 0; w < W; ++w) acc[w] -= v * source[w];
    }
    const double d = f.diag[i];
    for (int w = 0; w < W; ++w) y[w] = acc[w] / d;
  }
}

// L^T x = y on the rest's rows, first.
template <int W>
void backward_rest(const TreeFactor& f, double* Y) {
  for (size_t r = f.rest_rows.size(); r-- > 0;) {
    const int i = f.rest_rows[r];
    double* x = Y + static_cast<std::int64_t>(i) * W;
    const double d = f.diag[i];
    for (int w = 0; w < W; ++w) x[w] /= d;
    for (std::int64_t e = f.rest_ptr[r]; e < f.rest_ptr[r + 1]; ++e) {
      double* target = Y + static_cast<std::int64_t>(f.rest_col[e]) * W;
      const double v = f.rest_value[e];
      for (int w = 0; w < W; ++w) target[w] -= v * x[w];
    }
  }
}

// L^T x = y on part p's columns, after the rest.
template <int W>
void backward_part(const TreeFactor& f, int p, double* Y) {
  for (int c = f.part_ptr[p + 1]; c-- > f.part_ptr[p];) {
    const int j = f.part_cols[c];
    double* x = Y + static_cast<std::int64_t>(j) * W;
    double acc[W];
    for (int w = 0; w < W; ++w) acc[w] = x[w];
    for (std::int64_t e = f.col_ptr[j + 1]; e-- > f.col_ptr[j];) {
      const double* source = Y + static_cast<std::int64_t>(f.col_row[e]) * W;
      const double v = f.col_value[e];
      for (int w = 0; w < W; ++w) acc[w] -= v * source[w];
    }
    const double d = f.diag[j];
    for (int w = 0; w < W; ++w) x[w] = acc[w] / d;
  }
}

// B's columns [first, first + W) <- A^-1 of them, in the work arrays Y (n x W) and part_sums.
// On `threads` threads, the parts at once; on one (threads = 0, inside a parallel region of the
// caller's), the same operations one after the other.
template <int W>
void tree_solve(const TreeFactor& f, Eigen::Ref<Eigen::MatrixXd> B, Eigen::Index first, double* Y,
                double* part_sums, int threads) {
  const int parts = static_cast<int>(f.part_ptr.size()) - 1;
  const std::int64_t n = f.n;
  if (threads == 0) {
    for (std::int64_t k = 0; k < n; ++k)
      for (int w = 0; w < W; ++w) Y[k * W + w] = B(f.perm[k], first + w);
    for (int p = 0; p < parts; ++p) forward_part<W>(f, p, Y, part_sums);
    forward_rest<W>(f, Y, part_sums);
    backward_rest<W>(f, Y);
    for (int p = 0; p < parts; ++p) backward_part<W>(f, p, Y);
    for (std::int64_t k = 0; k < n; ++k)
      for (int w = 0; w < W; ++w) B(f.perm[k], first + w) = Y[k * W + w];
    return;
  }
#pragma omp parallel num_threads(threads)
  {
#pragma omp for schedule(static)
    for (std::int64_t k = 0; k < n; ++k)
      for (int w = 0; w < W; ++w) Y[k * W + w] = B(f.perm[k], first + w);
#pragma omp for schedule(static, 1)
    for (int p = 0; p < parts; ++p) forward_part<W>(f, p, Y, part_sums);
#pragma omp single
    {
      forward_rest<W>(f, Y, part_sums);
      backward_rest<W>(f, Y);
    }
#pragma omp for schedule(static, 1)
    for (int p = 0; p < parts; ++p) backward_part<W>(f, p, Y);
#pragma omp for schedule(static)
    for (std::int64_t k = 0; k < n; ++k)
      for (int w = 0; w < W; ++w) B(f.perm[k], first + w) = Y[k * W + w];
  }
}

// B's columns [first, last) in passes of up to kSolveWidth columns.
void tree_solve_columns(const TreeFactor& f, Eigen::Ref<Eigen::MatrixXd> B, Eigen::Index first,
                        Eigen::Index last, double* Y, double* part_sums, int threads) {
  while (first < last) {
    const Eigen::Index left = last - first;
    const int width = left >= 8 ? 8 : left >= 4 ? 4 : left >= 2 ? 2 : 1;
    switch (width) {
      case 8:
        tree_solve<8>(f, B, first, Y, part_sums, threads);
        break;
      case 4:
        tree_solve<4>(f, B, first, Y, part_sums, threads);
        break;
      case 2:
        tree_solve<2>(f, B, first, Y, part_sums, threads);
        break;
      default:
        tree_solve<1>(f, B, first, Y, part_sums, threads);
        break;
    }
    first += width;
  }
}

}  // namespace

struct SparseCholesky::State {
  cholmod_common common;
  cholmod_factor* factor = nullptr;  // supernodal only: parallel_columns keeps `tree` instead
  std::unique_ptr<TreeFactor> tree;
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
  if (solves == CholeskySolves::parallel_columns) {
    state_->tree = std::make_unique<TreeFactor>(make_tree_factor(*state_->factor));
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
  if (state_->tree) {
    const TreeFactor& tree = *state_->tree;
    const int parts = static_cast<int>(tree.part_ptr.size()) - 1;
    const int threads = std::clamp(max_threads > 0 ? max_threads : omp_get_max_threads(), 1, parts);
    tree_solve_columns(tree, B, 0, columns, tree.work.data(), tree.part_sums.data(), threads);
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
  if (state_->tree) bytes += sizeof(TreeFactor) + state_->tree->bytes();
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
