#include "lapmesh/spectrum.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>
#include <Spectra/SymEigsShiftSolver.h>

#include "blas.h"
#include "lapmesh/error.h"
#include "memory.h"
#include "sparse_cholesky.h"

// Method.
// Everything runs in mass-scaled coordinates psi = M^(1/2) phi, where the generalised problem
// L phi = lambda M phi becomes the standard symmetric one A psi = lambda psi with
// A = M^(-1/2) L M^(-1/2), and Phi^T M Phi = I becomes Psi^T Psi = I (plain BLAS-3 products).
// The shift-invert operator T = (A - sigma I)^(-1) = M^(1/2) (L - sigma M)^(-1) M^(1/2) has the
// wanted eigenvalues at the top, 1 / (lambda - sigma); L - sigma M is symmetric positive definite
// for sigma < 0 and is factorised once (CHOLMOD supernodal LL^T, Eigen's SimplicialLDLT when
// CHOLMOD fails).
//
// The shift: sigma = -2 pi / area, half of Weyl's estimate 4 pi / area of the first non-zero
// eigenvalue (area = sum of M; for the graph Laplacian it is n). A fixed tiny shift makes
// L - sigma M nearly singular on meshes of small area: on stanford-bunny.obj (area 0.057)
// sigma = -1e-8 gave eigenvalues off by 1e-2; a shift on the spectrum's own scale keeps the
// factor well conditioned whatever the units.
//
// Block Krylov-Schur (SpectrumMethod::block, the default past the dense limit): thick-restart
// block Lanczos on T with locking. The basis V (m columns) grows by blocks of b vectors, each one
// CHOLMOD solve with b right-hand sides, and keeps the Krylov relation T V = V H + V_next E, so
// every Ritz residual is ||E y|| and costs no vector operation. At a restart the best half of the
// Ritz vectors is kept (H becomes diagonal), and the converged ones at the top are locked: they
// leave V, so V stays m wide however large k is, and the new blocks are kept orthogonal to them.
// A locked vector is T u rather than u (one more smoothing step, read off the Krylov relation:
// no solve), whose residual is smaller by about the ratio of nu's; its leftover residual leaks
// into the later Ritz values, so groups end at a gap, never inside a close pair.
// Orthogonalisation is BLAS-3 (core/blas.h) and takes as long as the solves (nefertiti.obj,
// k = 100: 0.33 s against 0.40 s): per block, one pass against the locked vectors and the
// previous block (Lanczos' large terms), then a full pass against V. b = 4 for k <= 100 and 8
// above, m ~ 1.25 k (64..256): on nefertiti.obj (50k vertices) these were the fastest of b in
// 4..16 and m in 48..320 by 10-40 %, and still were (or tied) once the solves ran two column
// groups in parallel. Bigger b makes the solves cheaper per vector but the Krylov space
// converges more slowly per solve.
// Clusters: a Ritz pair is only locked when all above it (in nu) converged too and it is not
// among the last b (whose space is the least complete), and the run goes on past k until a
// strictly larger eigenvalue is locked, so a cluster cut by k is complete.
// Against one Spectra run (SpectrumMethod::lanczos, kept for comparison): its Krylov space must
// hold all k wanted vectors at once, and each Lanczos step re-orthogonalises against it one vector
// at a time (BLAS-2, bound by memory): on nefertiti.obj at k = 200 that took 25 s, the block
// method 4 s. Both use the one definite shift; moving the shift band by band (Vallet & Levy)
// would need indefinite factorisations of L - sigma M (simplicial LDL^T, no BLAS-3) and pays off
// only once the orthogonalisation against thousands of locked vectors dominates.
// Dense: meshes up to kDenseLimit vertices get the exact dense eigendecomposition.
// Crossovers: dense below 1,000 vertices (O(n^3), under a second there), block above it at every
// k; the block method beat one Spectra run at every k measured (50-200 on 50k vertices: 2-6x), so
// Spectra is never chosen automatically. Bands with moving shifts would be the next method past
// k ~ 1000 (k = 1000 on 100k vertices took 47 s, within its 120 s target, with one shift).

namespace lapmesh {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using SparseMatrix = Eigen::SparseMatrix<double>;

constexpr int kDenseLimit = 1000;         // automatic dense solve up to this many vertices
constexpr int kDenseMax = 4000;           // beyond this, even a requested dense solve is refused
constexpr double kResidualTolerance = 1e-8;   // convergence: ||T u - nu u|| / nu
// The block method also allows ||T u - nu u|| up to kSolveNoise ||T||: the solves carry errors of
// about cond(L - sigma M) eps relative to ||T||, which on nefertiti.obj stalled the residuals of
// pairs past the 100th at ~1.5e-8 nu (nu is ~200 times below ||T|| there). The A-residuals stay
// well inside kCheckTolerance: ~(1e-8 + 1e-10 ||T|| / nu), 1e-7 at the 1000th pair.
constexpr double kSolveNoise = 1e-10;
constexpr double kCheckTolerance = 1e-6;      // the final check on every returned pair (A-residual)
constexpr double kClusterTolerance = 1e-6;    // relative gap below which eigenvalues are "equal"

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

void check_cancel(const SpectrumOptions& options) {
  if (options.cancel && options.cancel->load(std::memory_order_relaxed)) throw Cancelled();
}

void report_progress(const SpectrumOptions& options, double fraction) {
  if (options.progress) options.progress(std::clamp(fraction, 0.0, 1.0));
}

// What a residual ||A u - theta u|| can be trusted to: relative to the spectrum's scale (|theta|,
// or |sigma| for the zero eigenvalues), but never below the rounding error of applying A itself,
// which is ~eps ||A|| (Gershgorin bound): meshes with tiny areas make A's entries huge.
class ResidualTolerance {
 public:
  ResidualTolerance(const SparseMatrix& L, const VectorXd& inv_sqrt_mass, double sigma)
      : spectrum_scale_(std::abs(sigma)) {
    double gershgorin = 0;
    for (Index j = 0; j < L.outerSize(); ++j) {
      double column = 0;
      for (SparseMatrix::InnerIterator it(L, j); it; ++it)
        column += std::abs(it.value()) * inv_sqrt_mass[it.row()];
      gershgorin = std::max(gershgorin, column * inv_sqrt_mass[j]);
    }
    rounding_ = 1e3 * std::numeric_limits<double>::epsilon() * gershgorin;
  }
  double operator()(double theta, double relative) const {
    return relative * std::max(std::abs(theta), spectrum_scale_) + rounding_;
  }
  double spectrum_scale() const { return spectrum_scale_; }

 private:
  double spectrum_scale_;
  double rounding_ = 0;
};

// Y = A X with A = M^(-1/2) L M^(-1/2); columns in parallel (L is column-major and symmetric,
// so each column is a scatter over L's columns with no shared writes).
void apply_scaled_laplacian(const SparseMatrix& L, const VectorXd& inv_sqrt_mass,
                            const Eigen::Ref<const MatrixXd>& X, Eigen::Ref<MatrixXd> Y) {
  const Index n = L.rows();
#pragma omp parallel for schedule(static)
  for (Index c = 0; c < X.cols(); ++c) {
    double* y = Y.col(c).data();
    std::fill(y, y + n, 0.0);
    const double* x = X.col(c).data();
    for (Index j = 0; j < n; ++j) {
      const double xj = x[j] * inv_sqrt_mass[j];
      for (SparseMatrix::InnerIterator it(L, j); it; ++it) y[it.row()] += it.value() * xj;
    }
    for (Index i = 0; i < n; ++i) y[i] *= inv_sqrt_mass[i];
  }
}

// T = M^(1/2) (L - sigma M)^(-1) M^(1/2), factorised once.
class ShiftInvert {
 public:
  ShiftInvert(const SparseMatrix& L, const VectorXd& mass, double sigma)
      : sqrt_mass_(mass.cwiseSqrt()) {
    SparseMatrix shifted = L;
    for (Index i = 0; i < L.rows(); ++i) shifted.coeffRef(i, i) -= sigma * mass[i];
    shifted.makeCompressed();
    try {
      cholesky_ = std::make_unique<SparseCholesky>(shifted);
    } catch (const NotPositiveDefinite&) {
      // A pivot rounded to <= 0 on a nearly singular shift: LDL^T does not need it positive.
      ldlt_.compute(shifted);
      if (ldlt_.info() != Eigen::Success)
        throw SolverError("spectrum: factorising L - sigma M failed");
    }
  }
  ShiftInvert(const ShiftInvert&) = delete;
  ShiftInvert& operator=(const ShiftInvert&) = delete;

  // Y = T X (Y may not alias X).
  void apply(const Eigen::Ref<const MatrixXd>& X, Eigen::Ref<MatrixXd> Y) const {
    Y = sqrt_mass_.asDiagonal() * X;
    if (cholesky_)
      cholesky_->solve_in_place(Y);
    else
      Y = ldlt_.solve(MatrixXd(Y));
    Y = sqrt_mass_.asDiagonal() * Y;
  }
  MatrixXd apply(const Eigen::Ref<const MatrixXd>& X) const {
    MatrixXd Y(X.rows(), X.cols());
    apply(X, Y);
    return Y;
  }
  Index size() const { return sqrt_mass_.size(); }

 private:
  VectorXd sqrt_mass_;
  std::unique_ptr<SparseCholesky> cholesky_;
  Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower> ldlt_;
};

// Eigenpairs in scaled coordinates, ascending.
struct ScaledPairs {
  VectorXd values;
  MatrixXd vectors;  // Psi, orthonormal
};

ScaledPairs dense_pairs(const SparseMatrix& L, const VectorXd& inv_sqrt_mass, int k) {
  const MatrixXd A = inv_sqrt_mass.asDiagonal() * MatrixXd(L) * inv_sqrt_mass.asDiagonal();
  Eigen::SelfAdjointEigenSolver<MatrixXd> solver(A);
  if (solver.info() != Eigen::Success) throw SolverError("spectrum: dense solve failed");
  return {solver.eigenvalues().head(k), solver.eigenvectors().leftCols(k)};
}

// Spectra's operator interface over ShiftInvert, counting applications for progress and
// checking the cancellation flag on each.
class SpectraShiftInvertOp {
 public:
  using Scalar = double;
  SpectraShiftInvertOp(const ShiftInvert& op, const SpectrumOptions& options, double expected)
      : op_(op), options_(options), expected_(expected) {}
  Index rows() const { return op_.size(); }
  Index cols() const { return op_.size(); }
  void set_shift(double) {}  // the factor is built for the solver's sigma beforehand
  void perform_op(const double* x_in, double* y_out) const {
    check_cancel(options_);
    Eigen::Map<const VectorXd> x(x_in, rows());
    Eigen::Map<VectorXd>(y_out, rows()) = op_.apply(x);
    report_progress(options_, ++applications_ / expected_);
  }

 private:
  const ShiftInvert& op_;
  const SpectrumOptions& options_;
  double expected_;
  mutable double applications_ = 0;
};

// Orthonormal basis of the range of W through the eigendecomposition of its Gram matrix,
// dropping directions whose squared size is below `floor`: W = Q R up to them. Q goes to W's
// leading columns (the rest is left unspecified); returns its column count, the rank. `scratch`
// (as large as W, not aliasing it) takes the product before it is copied back.
Index orthonormal_range(Eigen::Ref<MatrixXd> W, double floor, MatrixXd& R, Eigen::Ref<MatrixXd> scratch) {
  const MatrixXd gram = product_tn(W, W);
  Eigen::SelfAdjointEigenSolver<MatrixXd> eig(gram);
  std::vector<Index> keep;
  for (Index i = gram.rows() - 1; i >= 0; --i)
    if (eig.eigenvalues()[i] > floor) keep.push_back(i);
  const Index rank = static_cast<Index>(keep.size());
  MatrixXd transform(W.cols(), rank);
  R.resize(rank, W.cols());
  for (Index j = 0; j < rank; ++j) {
    const Index column = keep[static_cast<size_t>(j)];
    const double root = std::sqrt(eig.eigenvalues()[column]);
    transform.col(j) = eig.eigenvectors().col(column) / root;
    R.row(j) = root * eig.eigenvectors().col(column).transpose();
  }
  if (rank > 0) {
    gemm(false, W, transform, 1.0, 0.0, scratch.leftCols(rank));
    W.leftCols(rank) = scratch.leftCols(rank);
  }
  return rank;
}

// Rayleigh-Ritz with A on span(W), W orthonormal and close to an invariant subspace: the Ritz
// values ascending, and the Ritz vectors (rotated within clusters as A wants) in `vectors`.
// `scratch` is as large as W; neither may alias W.
VectorXd rayleigh_ritz(const SparseMatrix& L, const VectorXd& inv_sqrt_mass,
                       const Eigen::Ref<const MatrixXd>& W, Eigen::Ref<MatrixXd> scratch,
                       Eigen::Ref<MatrixXd> vectors) {
  apply_scaled_laplacian(L, inv_sqrt_mass, W, scratch);
  MatrixXd projected = product_tn(W, scratch);
  projected = 0.5 * (projected + projected.transpose()).eval();
  Eigen::SelfAdjointEigenSolver<MatrixXd> eig(projected);
  gemm(false, W, eig.eigenvectors(), 1.0, 0.0, vectors);
  return eig.eigenvalues();
}

// Spectra's vectors are eigenvectors of T to its tolerance; one more application of T and a
// Rayleigh-Ritz step give them small A-residuals too.
ScaledPairs lanczos_pairs(const SparseMatrix& L, const VectorXd& inv_sqrt_mass,
                          const ShiftInvert& op, double sigma, int wanted,
                          const SpectrumOptions& options) {
  const Index n = op.size();
  const Index ncv = std::min<Index>(n, std::max<Index>(2 * wanted + 1, wanted + 20));
  SpectraShiftInvertOp spectra_op(op, options, 3.0 * static_cast<double>(ncv));
  Spectra::SymEigsShiftSolver<SpectraShiftInvertOp> solver(spectra_op, wanted, ncv, sigma);
  solver.init();
  solver.compute(Spectra::SortRule::LargestMagn, 1000, kResidualTolerance,
                 Spectra::SortRule::SmallestAlge);
  if (solver.info() != Spectra::CompInfo::Successful)
    throw SolverError("spectrum: Lanczos did not converge");
  MatrixXd W = op.apply(solver.eigenvectors());
  // Twice: the Gram-matrix route leaves errors of cond(W)^2 eps, which a second pass on the
  // nearly orthonormal result removes.
  const Index count = W.cols();
  const double scale = W.colwise().squaredNorm().maxCoeff();
  MatrixXd unused, scratch(W.rows(), count);
  if (orthonormal_range(W, 1e-18 * scale, unused, scratch) != count ||
      orthonormal_range(W, 1e-3, unused, scratch) != count)
    throw SolverError("spectrum: converged vectors collapsed");
  ScaledPairs pairs;
  pairs.vectors.resize(W.rows(), count);
  pairs.values = rayleigh_ritz(L, inv_sqrt_mass, W, scratch, pairs.vectors);
  return pairs;
}

struct KrylovShape {
  Index block;  // b: vectors per Krylov block, solved together
  Index basis;  // m: columns of the Krylov basis at a restart (a multiple of b)
  Index kept;   // Ritz vectors kept at a thick restart
};

KrylovShape krylov_shape(int k, int basis_size, Index n) {
  KrylovShape shape;
  shape.block = k <= 100 ? 4 : 8;
  Index m = basis_size > 0 ? basis_size : std::clamp<Index>(k + k / 4, 64, 256);
  // The basis, the next block and the locked pairs (k and a cluster past it) must fit in R^n.
  m = std::min(m, n - k - 3 * shape.block);
  while (shape.block > 1 && m < 3 * shape.block) shape.block /= 2;
  shape.basis = std::max<Index>(3 * shape.block, m / shape.block * shape.block);
  shape.kept = shape.basis / 2;
  return shape;
}

// Block Krylov-Schur (thick-restart block Lanczos) on T with locking; see the method notes at the
// top. Invariant of the iteration: T V = V H + V_next E, with V = basis.leftCols(cols) orthonormal
// and orthogonal to the locked pairs, H = V^T T V, and the next block V_next = the b columns after
// V; E couples V_next to V's last block only (a new block) or to all of V (after a restart).
ScaledPairs block_pairs(const SparseMatrix& L, const VectorXd& inv_sqrt_mass,
                        const ShiftInvert& op, double sigma, const ResidualTolerance& tolerance,
                        int k, const SpectrumOptions& options) {
  const Index n = op.size();
  const KrylovShape shape = krylov_shape(k, options.basis_size, n);
  const Index b = shape.block, m = shape.basis;
  const Index capacity = std::min<Index>(n, k + 2 * b);  // locked pairs: k, the cluster past k
  MatrixXd locked(n, capacity);
  advise_huge_pages(locked);
  VectorXd locked_values(capacity);
  Index nlocked = 0;

  std::mt19937 random(12345);
  std::normal_distribution<double> normal;
  MatrixXd basis(n, m + b), block(n, b), block_scratch(n, b);
  MatrixXd restarted_buffer(n, m);  // reused: fresh memory is slow (see advise_huge_pages)
  advise_huge_pages(basis);
  advise_huge_pages(restarted_buffer);
  MatrixXd H = MatrixXd::Zero(m + b, m + b);

  // Orthonormalises block's leading `count` columns against the locked pairs and the first `cols`
  // basis vectors and stores them as basis columns from `cols` on; returns how many it stored
  // and R, with block_in = V coefficients + basis_new R (the Krylov relation's new entries).
  // Classical Gram-Schmidt (BLAS-3) in two passes, each followed by an orthonormalisation. The
  // first pass may be restricted to the columns from `first` on, where a Lanczos step's large
  // components lie (older blocks only carry rounding errors, which the second, full pass
  // removes): half the flops of two full passes, as accurate. The locked pairs are eigenvectors:
  // T v for v orthogonal to them has only residual-sized components along them, no
  // cancellation, so one pass suffices for them. A direction that loses all but 1e-10 of its
  // size to the projection is in the space already and is dropped.
  auto orthonormalize_into_basis = [&](Index cols, Index count, MatrixXd& coefficients, Index first) {
    auto target = block.leftCols(count);
    const double scale = target.colwise().squaredNorm().maxCoeff();
    coefficients = MatrixXd::Zero(cols, count);
    MatrixXd total_R = MatrixXd::Identity(count, count);
    Index rank = count;
    for (int pass = 0; pass < 2 && rank > 0; ++pass) {
      auto current = block.leftCols(rank);
      if (nlocked > 0 && pass == 0)
        gemm(false, locked.leftCols(nlocked), product_tn(locked.leftCols(nlocked), current), -1.0, 1.0, current);
      const Index from = pass == 0 ? first : 0;
      if (cols > from) {
        const auto against = basis.middleCols(from, cols - from);
        const MatrixXd c = product_tn(against, current);
        gemm(false, against, c, -1.0, 1.0, current);
        coefficients.bottomRows(cols - from) += c * total_R;
      }
      MatrixXd R;
      rank = orthonormal_range(current, pass == 0 ? 1e-20 * scale : 1e-4, R, block_scratch.leftCols(rank));
      total_R = (R * total_R).eval();
    }
    basis.middleCols(cols, rank) = block.leftCols(rank);
    return std::pair<Index, MatrixXd>(rank, total_R);
  };
  // Makes basis columns [cols, cols + b) the next block from block's leading `count` columns,
  // filling up with fresh random directions where they fall short (an invariant subspace was
  // found). Fresh directions have been through T twice: a raw random vector's rough part would
  // spoil the A-residuals of the Ritz vectors built from it, which are locked as they are.
  // Returns R: block = V C + V_next R.
  auto set_next_block = [&](Index cols, Index count, MatrixXd& coefficients, Index first) {
    auto [rank, R] = orthonormalize_into_basis(cols, count, coefficients, first);
    MatrixXd coupling = MatrixXd::Zero(b, count);
    coupling.topRows(rank) = R;
    for (int attempt = 0; rank < b; ++attempt) {
      if (attempt > 3) throw SolverError("spectrum: no directions left to extend the Krylov space");
      const Index missing = b - rank;
      block.leftCols(missing) =
          op.apply(op.apply(MatrixXd::NullaryExpr(n, missing, [&]() { return normal(random); })));
      MatrixXd unused;
      rank += orthonormalize_into_basis(cols + rank, missing, unused, 0).first;
    }
    return coupling;
  };

  const double scale_floor = tolerance.spectrum_scale();
  auto done = [&]() {
    if (nlocked <= k) return false;
    const double last = locked_values[k - 1];
    return locked_values[nlocked - 1] - last >
           kClusterTolerance * std::max(std::abs(last), scale_floor);
  };

  // Hands the pairs locked so far to options.locked_pairs (throttled, see spectrum.h): sorted
  // (a group's values may interleave with the previous group's within the tolerance) and
  // unscaled, phi = M^(-1/2) psi, into fresh memory: the solver's own buffers are not shared.
  Index published = 0;
  auto last_published = Clock::now();
  double publish_seconds = 0;
  auto publish_locked = [&]() {
    const Index count = std::min<Index>(nlocked, k);
    if (!options.locked_pairs || count <= published) return;
    const double since = seconds_since(last_published);
    if (since < options.locked_pairs_interval || since < 10 * publish_seconds) return;
    const auto start = Clock::now();
    std::vector<Index> order(static_cast<size_t>(nlocked));
    for (Index i = 0; i < nlocked; ++i) order[static_cast<size_t>(i)] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](Index a, Index c) { return locked_values[a] < locked_values[c]; });
    VectorXd values(count);
    MatrixXd vectors(n, count);
    for (Index j = 0; j < count; ++j) {
      const Index source = order[static_cast<size_t>(j)];
      values[j] = locked_values[source];
      vectors.col(j) = inv_sqrt_mass.cwiseProduct(locked.col(source));
    }
    options.locked_pairs(std::move(values), std::move(vectors));
    published = count;
    last_published = Clock::now();
    publish_seconds = seconds_since(start);
  };

  const double nu_max = 1.0 / -sigma;  // ||T||: the eigenvalues lambda are >= 0
  Index cols = 0;  // basis columns in V; the next block follows them
  MatrixXd coefficients;
  set_next_block(0, 0, coefficients, 0);
  Index restart_columns = 0;  // kept Ritz vectors: the first new block couples to all of them
  int stalled_cycles = 0;
  while (!done()) {
    // Extend V block by block: W = T V_next, projected on V and V_next gives H's new columns, the
    // remainder is the new next block.
    while (cols + b <= m) {
      check_cancel(options);
      op.apply(basis.middleCols(cols, b), block);
      const MatrixXd coupling =
          set_next_block(cols + b, b, coefficients, cols == restart_columns ? 0 : cols - b);
      H.block(0, cols, cols + b, b) = coefficients;
      H.block(cols, 0, b, cols + b) = coefficients.transpose();
      H.block(cols, cols, b, b) = 0.5 * (coefficients.bottomRows(b) + coefficients.bottomRows(b).transpose());
      H.block(cols + b, cols, b, b) = coupling;
      cols += b;
    }

    // Rayleigh-Ritz with T: Ritz values nu = 1 / (lambda - sigma), largest first. The residual of
    // the Ritz pair (nu, V y) is V_next E y: its norm is ||E y|| and costs no vector operation.
    Eigen::SelfAdjointEigenSolver<MatrixXd> ritz(H.topLeftCorner(cols, cols));
    const VectorXd nu = ritz.eigenvalues().reverse();
    const MatrixXd Y = ritz.eigenvectors().rowwise().reverse();
    const MatrixXd coupling = H.block(cols, 0, b, cols) * Y;  // E Y
    // Ritz values of the last block are unreliable (their space is the least complete).
    const Index trusted = cols - b, needed = capacity - nlocked;
    Index accepted = 0;
    while (accepted < std::min(trusted, needed) &&
           coupling.col(accepted).norm() <= kResidualTolerance * nu[accepted] + kSolveNoise * nu_max)
      ++accepted;
    // A locked vector's residual lies mostly along its nearest neighbours in the spectrum, and it
    // caps how small a neighbour's residual can get once the neighbour must stay orthogonal to
    // it: splitting a close pair stalls the one left behind at the tolerance. So the group ends
    // at the widest relative gap among its last quarter.
    if (accepted > 1 && accepted < cols) {
      Index best = accepted;
      double widest = (nu[accepted - 1] - nu[accepted]) / nu[accepted - 1];
      for (Index end = accepted - 1; end >= std::max<Index>(1, accepted - (accepted + 3) / 4); --end) {
        const double gap = (nu[end - 1] - nu[end]) / nu[end - 1];
        if (gap > widest) widest = gap, best = end;
      }
      accepted = best;
    }
    const Index keep = std::min(shape.kept, m - b - accepted);

    // One product with [V V_next] gives the kept Ritz vectors V y and the accepted ones smoothed
    // once more, T u = nu u + V_next E y (Krylov relation: no solve). T u has far smaller
    // residuals than u, which matters: each locked pair's residual leaks into the later, smaller
    // Ritz values, amplified by the ratio of their nu.
    auto restarted = restarted_buffer.leftCols(accepted + keep);
    {
      MatrixXd coefficients = MatrixXd::Zero(cols + b, accepted + keep);
      coefficients.topLeftCorner(cols, accepted) = Y.leftCols(accepted) * nu.head(accepted).asDiagonal();
      coefficients.bottomLeftCorner(b, accepted) = coupling.leftCols(accepted);
      coefficients.block(0, accepted, cols, keep) = Y.middleCols(accepted, keep);
      gemm(false, basis.leftCols(cols + b), coefficients, 1.0, 0.0, restarted);
    }
    if (accepted > 0) {
      // T u is orthogonal to the locked pairs and the kept vectors already (so are u and V_next);
      // orthonormalised within the group and rotated by a Rayleigh-Ritz step with A, it is locked.
      // V's columns are free now (the restart reads `restarted` and V_next only): scratch.
      MatrixXd unused;
      auto group = restarted.leftCols(accepted);
      auto scratch = basis.leftCols(accepted);
      if (orthonormal_range(group, 1e-4 * nu[accepted - 1] * nu[accepted - 1], unused, scratch) != accepted)
        throw SolverError("spectrum: converged vectors collapsed");
      locked_values.segment(nlocked, accepted) =
          rayleigh_ritz(L, inv_sqrt_mass, group, scratch, locked.middleCols(nlocked, accepted));
      nlocked += accepted;
      stalled_cycles = 0;
    } else if (++stalled_cycles > 100) {
      throw SolverError("spectrum: block Krylov iteration did not converge");
    }
    if (nlocked == capacity && !done())
      throw ParameterError("spectrum: a cluster of equal eigenvalues extends more than " +
                           std::to_string(2 * b) + " past k = " + std::to_string(k) +
                           "; ask for a larger k");
    report_progress(options, static_cast<double>(std::min<Index>(nlocked, k)) / k);
    if (done()) break;
    publish_locked();

    // Thick restart: V = the kept Ritz vectors (H = diag(nu)), V_next as it was but orthogonal to
    // the new locked T u (it is off by their residual, ~1e-8), so E becomes R E Y.
    block = basis.middleCols(cols, b);
    basis.leftCols(keep) = restarted.rightCols(keep);
    cols = keep;
    restart_columns = keep;
    const MatrixXd R = set_next_block(cols, b, coefficients, 0);
    H.setZero();
    H.topLeftCorner(keep, keep) = nu.segment(accepted, keep).asDiagonal();
    H.block(keep, 0, b, keep) = R * coupling.middleCols(accepted, keep);
    H.block(0, keep, keep, b) = H.block(keep, 0, b, keep).transpose();
  }
  // Groups are locked in ascending order, but a group's Rayleigh-Ritz values may interleave with
  // the next group's within the tolerance: sort to be exact, in place (following the cycles of
  // the permutation), so the basis is never held twice.
  std::vector<Index> order(static_cast<size_t>(nlocked));
  for (Index i = 0; i < nlocked; ++i) order[static_cast<size_t>(i)] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](Index a, Index c) { return locked_values[a] < locked_values[c]; });
  std::vector<bool> placed(static_cast<size_t>(nlocked), false);
  VectorXd carried;
  for (Index start = 0; start < nlocked; ++start) {
    if (placed[static_cast<size_t>(start)]) continue;
    carried = locked.col(start);
    const double carried_value = locked_values[start];
    Index target = start;
    for (Index source = order[static_cast<size_t>(target)]; source != start;
         target = source, source = order[static_cast<size_t>(target)]) {
      locked.col(target) = locked.col(source);
      locked_values[target] = locked_values[source];
      placed[static_cast<size_t>(target)] = true;
    }
    locked.col(target) = carried;
    locked_values[target] = carried_value;
    placed[static_cast<size_t>(target)] = true;
  }
  locked.conservativeResize(Eigen::NoChange, k);
  return {locked_values.head(k), std::move(locked)};
}

// The checks every returned basis passes: residuals of all pairs, and orthonormality probed
// with random vectors (an O(n k) estimate of ||Psi^T Psi - I||).
void check_pairs(const SparseMatrix& L, const VectorXd& inv_sqrt_mass, const ScaledPairs& pairs,
                 const ResidualTolerance& tolerance) {
  const Index n = pairs.vectors.rows(), k = pairs.vectors.cols();
  constexpr Index kChunk = 64;  // columns at a time: the check needs no second n x k matrix
  MatrixXd applied(n, std::min(k, kChunk));
  for (Index first = 0; first < k; first += kChunk) {
    const Index count = std::min(kChunk, k - first);
    apply_scaled_laplacian(L, inv_sqrt_mass, pairs.vectors.middleCols(first, count), applied.leftCols(count));
    for (Index i = first; i < first + count; ++i) {
      const double lambda = pairs.values[i];
      const double residual = (applied.col(i - first) - lambda * pairs.vectors.col(i)).norm();
      if (!(residual <= tolerance(lambda, kCheckTolerance))) {
        char message[160];
        std::snprintf(message, sizeof message,
                      "spectrum: eigenpair %ld (lambda %.6g) has residual %.3g, above %.3g",
                      static_cast<long>(i), lambda, residual, tolerance(lambda, kCheckTolerance));
        throw SolverError(message);
      }
    }
  }
  std::mt19937 random(7);
  std::normal_distribution<double> normal;
  const MatrixXd probes = MatrixXd::NullaryExpr(k, 4, [&]() { return normal(random); });
  const MatrixXd defect = product_tn(pairs.vectors, product_nn(pairs.vectors, probes)) - probes;
  if (!(defect.cwiseAbs().maxCoeff() <= 1e-10 * probes.cwiseAbs().maxCoeff() * std::sqrt(double(k))))
    throw SolverError("spectrum: the eigenvectors lost M-orthonormality");
}

}  // namespace

int max_eigenpairs(int vertices) { return vertices <= kDenseLimit ? vertices : vertices / 2; }

Eigenbasis compute_eigenbasis(const SparseMatrix& L, const VectorXd& mass,
                              const SpectrumOptions& options, SpectrumTimings* timings) {
  const Index n = L.rows();
  if (L.cols() != n || mass.size() != n)
    throw ParameterError("spectrum: L is " + std::to_string(L.rows()) + " x " +
                         std::to_string(L.cols()) + " but the mass has " +
                         std::to_string(mass.size()) + " entries");
  for (Index i = 0; i < n; ++i)
    if (!(mass[i] > 0) || !std::isfinite(mass[i]))
      throw InputError("spectrum: vertex " + std::to_string(i) +
                       " has no area (every triangle around it is degenerate)");
  const int k = options.k;
  if (k < 1) throw ParameterError("spectrum: k must be at least 1 (got " + std::to_string(k) + ")");
  SpectrumMethod method = options.method;
  if (method == SpectrumMethod::automatic)
    method = n <= kDenseLimit ? SpectrumMethod::dense : SpectrumMethod::block;
  if (method == SpectrumMethod::dense) {
    if (k > n)
      throw ParameterError("spectrum: k = " + std::to_string(k) + " exceeds the " +
                           std::to_string(n) + " vertices");
    if (n > kDenseMax)
      throw ParameterError("spectrum: the dense solve is for meshes of at most " +
                           std::to_string(kDenseMax) + " vertices");
  } else if (k > n / 2) {
    throw ParameterError("spectrum: k = " + std::to_string(k) + " is too large for " +
                         std::to_string(n) + " vertices (at most " + std::to_string(n / 2) +
                         " eigenpairs on meshes over " + std::to_string(kDenseLimit) +
                         " vertices)");
  }

  const VectorXd inv_sqrt_mass = mass.cwiseSqrt().cwiseInverse();
  const double area = mass.sum();
  const double sigma = -2.0 * std::numbers::pi / area;
  const ResidualTolerance tolerance(L, inv_sqrt_mass, sigma);
  SpectrumTimings local;
  report_progress(options, 0.0);
  check_cancel(options);
  ScaledPairs pairs;
  // "iterations" is everything after the factorisation, the final checks included.
  auto start = Clock::now();
  if (method == SpectrumMethod::dense) {
    pairs = dense_pairs(L, inv_sqrt_mass, k);
  } else {
    const ShiftInvert op(L, mass, sigma);
    local.factorization_seconds = seconds_since(start);
    check_cancel(options);
    start = Clock::now();
    if (method == SpectrumMethod::lanczos) {
      // A margin past k, so that a cluster cut by k is complete in the answer.
      const int wanted = std::min<int>(static_cast<int>(n / 2), k + std::max(8, k / 10));
      pairs = lanczos_pairs(L, inv_sqrt_mass, op, sigma, wanted, options);
      pairs.values.conservativeResize(k);
      pairs.vectors.conservativeResize(Eigen::NoChange, k);
    } else {
      pairs = block_pairs(L, inv_sqrt_mass, op, sigma, tolerance, k, options);
    }
  }
  check_pairs(L, inv_sqrt_mass, pairs, tolerance);

  Eigenbasis basis;
  basis.eigenvalues = std::move(pairs.values);
  pairs.vectors = inv_sqrt_mass.asDiagonal() * pairs.vectors;  // in place: no fresh n x k pages
  basis.vectors = std::move(pairs.vectors);
  local.iteration_seconds = seconds_since(start);
  basis.mass = mass;
  if (timings) {
    timings->factorization_seconds = local.factorization_seconds;
    timings->iteration_seconds = local.iteration_seconds;
  }
  report_progress(options, 1.0);
  return basis;
}

Eigenbasis compute_eigenbasis(const Mesh& mesh, LaplacianKind laplacian_kind, MassKind mass_kind,
                              const SpectrumOptions& options, SpectrumTimings* timings) {
  const auto start = Clock::now();
  const SparseMatrix L = laplacian(laplacian_kind, mesh.positions, mesh.triangles);
  const VectorXd mass = laplacian_kind == LaplacianKind::graph
                            ? VectorXd::Ones(mesh.vertex_count())
                            : vertex_areas(mass_kind, mesh.positions, mesh.triangles);
  const double assembly = seconds_since(start);
  Eigenbasis basis = compute_eigenbasis(L, mass, options, timings);
  basis.laplacian = laplacian_kind;
  basis.mass_kind = mass_kind;
  if (timings) timings->assembly_seconds = assembly;
  return basis;
}

}  // namespace lapmesh
