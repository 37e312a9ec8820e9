#include "core/spectrum.h"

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

#include <Eigen/CholmodSupport>
#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>
#include <Spectra/SymEigsShiftSolver.h>

#include "core/error.h"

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
// Single Lanczos run (Spectra, SpectrumMethod::lanczos): its Krylov space must hold all k wanted
// vectors at once, and every restart re-orthogonalises O(n k^2); at k = 200 the iterations, not
// the factorisation, dominate (the issue measured 20 s on a 41k sphere).
//
// Block method (SpectrumMethod::block): the spectrum is computed band by band, in the spirit of
// Vallet & Levy 2008 but with the single definite factor: each band's space holds the retained
// (thick-restart) Ritz vectors plus block Krylov steps from their residual directions (one
// CHOLMOD solve with b right-hand sides per step), kept orthogonal to the pairs already locked;
// Rayleigh-Ritz with T; the converged pairs at the bottom are locked in ascending order and
// polished (one more application of T and Rayleigh-Ritz with A, for small A-residuals). Locked
// pairs leave the Krylov spaces, so the spaces stay ~3 bands wide however large k is.
// Orthogonalisation is BLAS-3 (dgemm); CHOLMOD/OpenBLAS and the sparse products use both cores.
// Clusters: a Ritz pair is only locked when all below it converged too and it is not among the
// last b Ritz values (whose space is the least complete), retained vectors are re-orthogonalised
// against new locked ones (else T amplifies the remainder into ghost copies), and the run goes
// on past k until a strictly larger eigenvalue is locked, so a cluster cut by k is complete.
// Crossover: not settled. With one definite shift both methods need Krylov spaces that resolve
// the relative gaps of 1 / (lambda - sigma) near lambda_k, and on this (heavily shared) 2-core
// machine the block method was not yet measured faster than one Spectra run at k <= 200, so the
// automatic choice is Spectra's Lanczos; bench/run_spectrum_bench.sh --methods "lanczos block"
// measures both. Moving the shift band by band (Vallet & Levy) needs indefinite factorisations
// (simplicial LDL^T, no BLAS-3) and is the next step for k in the thousands.
// Dense: meshes up to kDenseLimit vertices get the exact dense eigendecomposition.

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

// Dense products through the BLAS (OpenBLAS here): Eigen's own GEMM, built without -march,
// runs these tall-skinny products (n x p by p x q, and A^T B with inner size n) about 10x slower.
extern "C" void dgemm_(const char* transa, const char* transb, const int* m, const int* n,
                       const int* k, const double* alpha, const double* a, const int* lda,
                       const double* b, const int* ldb, const double* beta, double* c,
                       const int* ldc);

// C = alpha op(A) B + beta C, op(A) = A^T when transpose_a.
void gemm(bool transpose_a, const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
          double alpha, double beta, Eigen::Ref<MatrixXd> C) {
  const int m = static_cast<int>(C.rows()), n = static_cast<int>(C.cols());
  const int inner = static_cast<int>(B.rows());
  if (m == 0 || n == 0) return;
  if (inner == 0) {
    C *= beta;
    return;
  }
  const int lda = static_cast<int>(A.outerStride()), ldb = static_cast<int>(B.outerStride());
  const int ldc = static_cast<int>(C.outerStride());
  dgemm_(transpose_a ? "T" : "N", "N", &m, &n, &inner, &alpha, A.data(), &lda, B.data(), &ldb,
         &beta, C.data(), &ldc);
}

// A^T B and A B.
MatrixXd product_tn(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B) {
  MatrixXd C(A.cols(), B.cols());
  gemm(true, A, B, 1.0, 0.0, C);
  return C;
}
MatrixXd product_nn(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B) {
  MatrixXd C(A.rows(), B.cols());
  gemm(false, A, B, 1.0, 0.0, C);
  return C;
}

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
    cholmod_.compute(shifted);
    if (cholmod_.info() == Eigen::Success) return;
    use_cholmod_ = false;
    ldlt_.compute(shifted);
    if (ldlt_.info() != Eigen::Success)
      throw std::runtime_error("spectrum: factorising L - sigma M failed");
  }
  ShiftInvert(const ShiftInvert&) = delete;
  ShiftInvert& operator=(const ShiftInvert&) = delete;

  MatrixXd apply(const Eigen::Ref<const MatrixXd>& X) const {
    const MatrixXd scaled = sqrt_mass_.asDiagonal() * X;
    MatrixXd solved = use_cholmod_ ? MatrixXd(cholmod_.solve(scaled)) : MatrixXd(ldlt_.solve(scaled));
    return sqrt_mass_.asDiagonal() * solved;
  }
  Index size() const { return sqrt_mass_.size(); }

 private:
  VectorXd sqrt_mass_;
  bool use_cholmod_ = true;
  Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> cholmod_;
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
  if (solver.info() != Eigen::Success) throw std::runtime_error("spectrum: dense solve failed");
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

// Makes W orthonormal and orthogonal to the columns of `locked` and `basis` (both orthonormal),
// dropping the directions W adds nothing in (relative size below 1e-9). Classical Gram-Schmidt
// in blocks, twice, for orthogonality to working precision.
MatrixXd orthonormalize(MatrixXd W, const Eigen::Ref<const MatrixXd>& locked,
                        const Eigen::Ref<const MatrixXd>& basis) {
  const double scale = W.colwise().squaredNorm().maxCoeff();
  if (!(scale > 0)) return MatrixXd(W.rows(), 0);
  for (int pass = 0; pass < 2; ++pass) {
    if (locked.cols() > 0) gemm(false, locked, product_tn(locked, W), -1.0, 1.0, W);
    if (basis.cols() > 0) gemm(false, basis, product_tn(basis, W), -1.0, 1.0, W);
    const MatrixXd gram = product_tn(W, W);
    Eigen::SelfAdjointEigenSolver<MatrixXd> eig(gram);
    const double floor = pass == 0 ? 1e-18 * scale : 1e-3;  // pass 2: W is nearly orthonormal
    std::vector<Index> keep;
    for (Index i = 0; i < gram.rows(); ++i)
      if (eig.eigenvalues()[i] > floor) keep.push_back(i);
    MatrixXd transform(gram.rows(), static_cast<Index>(keep.size()));
    for (size_t j = 0; j < keep.size(); ++j)
      transform.col(static_cast<Index>(j)) =
          eig.eigenvectors().col(keep[j]) / std::sqrt(eig.eigenvalues()[keep[j]]);
    W = product_nn(W, transform);
    if (W.cols() == 0) break;
  }
  return W;
}

// Rayleigh-Ritz with A on span(W) (W orthonormalised first, against `locked` too), for W close
// to an invariant subspace: gives the pairs ascending, rotated within clusters as A wants.
ScaledPairs rayleigh_ritz(const SparseMatrix& L, const VectorXd& inv_sqrt_mass, MatrixXd W,
                          const Eigen::Ref<const MatrixXd>& locked) {
  const Index count = W.cols();
  W = orthonormalize(std::move(W), locked, MatrixXd(W.rows(), 0));
  if (W.cols() != count) throw std::runtime_error("spectrum: converged vectors collapsed");
  MatrixXd applied(W.rows(), count);
  apply_scaled_laplacian(L, inv_sqrt_mass, W, applied);
  MatrixXd projected = product_tn(W, applied);
  projected = 0.5 * (projected + projected.transpose()).eval();
  Eigen::SelfAdjointEigenSolver<MatrixXd> eig(projected);
  return {eig.eigenvalues(), product_nn(W, eig.eigenvectors())};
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
    throw std::runtime_error("spectrum: Lanczos did not converge");
  return rayleigh_ritz(L, inv_sqrt_mass, op.apply(solver.eigenvectors()), MatrixXd(op.size(), 0));
}

struct BlockShape {
  int block;  // b: vectors per Krylov block (and per solve)
  int steps;  // s: solves per band
};

BlockShape block_shape(int wanted, int band_size, Index n) {
  const int band = band_size > 0 ? band_size : std::clamp(wanted / 3, 16, 120);
  BlockShape shape;
  shape.block = std::clamp(band / 2, 8, 64);
  shape.steps = std::max(2, (3 * band + shape.block - 1) / shape.block - 1);
  const Index room = n / 2;  // the Krylov space must stay well inside the space
  while (shape.steps > 2 && static_cast<Index>(shape.block) * (shape.steps + 1) > room) --shape.steps;
  while (shape.block > 1 && static_cast<Index>(shape.block) * (shape.steps + 1) > room) --shape.block;
  return shape;
}

ScaledPairs block_pairs(const SparseMatrix& L, const VectorXd& inv_sqrt_mass,
                        const ShiftInvert& op, double sigma, const ResidualTolerance& tolerance,
                        int k, const SpectrumOptions& options) {
  const Index n = op.size();
  const BlockShape shape = block_shape(k, options.band_size, n);
  const Index b = shape.block;
  const Index capacity = std::min<Index>(n, k + 2 * b);  // locked pairs: k, the cluster past k
  MatrixXd locked(n, capacity);
  VectorXd locked_values(capacity);
  Index nlocked = 0;

  std::mt19937 random(12345);
  std::normal_distribution<double> normal;
  // Every direction entering a Krylov space has been through T at least once: a raw random
  // vector's rough part would dominate the A-residuals of the Ritz vectors built from it.
  auto smooth_random = [&](Index count) {
    return op.apply(MatrixXd::NullaryExpr(n, count, [&]() { return normal(random); }));
  };

  const double scale_floor = tolerance.spectrum_scale();
  auto done = [&]() {
    if (nlocked <= k) return false;
    const double last = locked_values[k - 1];
    return locked_values[nlocked - 1] - last >
           kClusterTolerance * std::max(std::abs(last), scale_floor);
  };

  const Index max_dim = b * (shape.steps + 1);
  const Index max_retained = max_dim - 2 * b;
  MatrixXd basis(n, max_dim), applied(n, max_dim);  // V and T V
  MatrixXd retained, retained_applied;  // thick restart: unconverged Ritz vectors u and T u
  int stalled_bands = 0;
  while (!done()) {
    // The band's space: the retained Ritz vectors, then block Krylov steps from the residual
    // directions of the best b of them (T u orthogonalised against the space is the residual),
    // all kept orthogonal to the locked pairs.
    Index cols = retained.cols();
    basis.leftCols(cols) = retained;
    applied.leftCols(cols) = retained_applied;
    MatrixXd block = cols >= b ? MatrixXd(retained_applied.leftCols(b)) : smooth_random(b);
    while (cols < max_dim) {
      check_cancel(options);
      block = orthonormalize(std::move(block), locked.leftCols(nlocked), basis.leftCols(cols));
      if (block.cols() < b) {
        // Converged directions fall out of the block; fresh ones keep the space growing.
        MatrixXd grown(n, b);
        grown << block, smooth_random(b - block.cols());
        block = orthonormalize(std::move(grown), locked.leftCols(nlocked), basis.leftCols(cols));
      }
      const Index add = std::min<Index>(block.cols(), max_dim - cols);
      if (add == 0) break;
      basis.middleCols(cols, add) = block.leftCols(add);
      applied.middleCols(cols, add) = op.apply(block.leftCols(add));
      block = applied.middleCols(cols, add);
      cols += add;
    }

    // Rayleigh-Ritz with T: Ritz values nu = 1 / (lambda - sigma), largest first.
    MatrixXd projected = product_tn(basis.leftCols(cols), applied.leftCols(cols));
    projected = 0.5 * (projected + projected.transpose()).eval();
    Eigen::SelfAdjointEigenSolver<MatrixXd> ritz(projected);
    const VectorXd nu = ritz.eigenvalues().reverse();
    // Ritz values of the last block are unreliable (their space is the least complete).
    const Index trusted = std::max<Index>(0, cols - b);
    const Index needed = capacity - nlocked;
    const Index formed = std::min<Index>(cols, std::min(trusted, needed) + max_retained);
    const MatrixXd coefficients = ritz.eigenvectors().rowwise().reverse().leftCols(formed);
    const MatrixXd ritz_vectors = product_nn(basis.leftCols(cols), coefficients);
    const MatrixXd smoothed = product_nn(applied.leftCols(cols), coefficients);  // T u = nu u + r
    Index accepted = 0;
    while (accepted < std::min(trusted, needed)) {
      const double residual = (smoothed.col(accepted) - nu[accepted] * ritz_vectors.col(accepted)).norm();
      if (!(residual <= kResidualTolerance * nu[accepted])) break;
      ++accepted;
    }
    if (accepted > 0) {
      // Lock T u rather than u (one more smoothing step: small A-residuals), re-orthonormalised
      // and rotated by a Rayleigh-Ritz step with A within the group.
      const ScaledPairs group = rayleigh_ritz(L, inv_sqrt_mass, smoothed.leftCols(accepted),
                                              locked.leftCols(nlocked));
      locked.middleCols(nlocked, accepted) = group.vectors;
      locked_values.segment(nlocked, accepted) = group.values;
      nlocked += accepted;
      stalled_bands = 0;
    } else if (++stalled_bands > 50) {
      throw std::runtime_error("spectrum: block Krylov iteration did not converge");
    }
    if (nlocked == capacity && !done())
      throw ParameterError("spectrum: a cluster of equal eigenvalues extends more than " +
                           std::to_string(2 * b) + " past k = " + std::to_string(k) +
                           "; ask for a larger k");
    const Index keep = std::min<Index>(formed - accepted, max_retained);
    retained = ritz_vectors.middleCols(accepted, keep);
    retained_applied = smoothed.middleCols(accepted, keep);
    if (accepted > 0) {
      // The retained u are orthogonal to the locked group's u but not quite to its rotated T u
      // (off by the residual, ~1e-8): project that out, or T would amplify it into a ghost copy
      // of a locked pair. The locked vectors are eigenvectors, so T of the projection is known.
      const auto group = locked.middleCols(nlocked - accepted, accepted);
      const MatrixXd overlap = product_tn(group, retained);
      const VectorXd group_nu =
          (locked_values.segment(nlocked - accepted, accepted).array() - sigma).inverse();
      gemm(false, group, overlap, -1.0, 1.0, retained);
      gemm(false, group, group_nu.asDiagonal() * overlap, -1.0, 1.0, retained_applied);
    }
    report_progress(options, static_cast<double>(std::min<Index>(nlocked, k)) / k);
  }
  // Groups are locked in ascending order, but a group's Rayleigh-Ritz values may interleave with
  // the next group's within the tolerance: sort to be exact.
  std::vector<Index> order(static_cast<size_t>(nlocked));
  for (Index i = 0; i < nlocked; ++i) order[static_cast<size_t>(i)] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](Index a, Index c) { return locked_values[a] < locked_values[c]; });
  ScaledPairs pairs{VectorXd(k), MatrixXd(n, k)};
  for (Index i = 0; i < k; ++i) {
    pairs.values[i] = locked_values[order[static_cast<size_t>(i)]];
    pairs.vectors.col(i) = locked.col(order[static_cast<size_t>(i)]);
  }
  return pairs;
}

// The checks every returned basis passes: residuals of all pairs, and orthonormality probed
// with random vectors (an O(n k) estimate of ||Psi^T Psi - I||).
void check_pairs(const SparseMatrix& L, const VectorXd& inv_sqrt_mass, const ScaledPairs& pairs,
                 const ResidualTolerance& tolerance) {
  const Index n = pairs.vectors.rows(), k = pairs.vectors.cols();
  MatrixXd applied(n, k);
  apply_scaled_laplacian(L, inv_sqrt_mass, pairs.vectors, applied);
  for (Index i = 0; i < k; ++i) {
    const double lambda = pairs.values[i];
    const double residual = (applied.col(i) - lambda * pairs.vectors.col(i)).norm();
    if (!(residual <= tolerance(lambda, kCheckTolerance))) {
      char message[160];
      std::snprintf(message, sizeof message,
                    "spectrum: eigenpair %ld (lambda %.6g) has residual %.3g, above %.3g",
                    static_cast<long>(i), lambda, residual, tolerance(lambda, kCheckTolerance));
      throw std::runtime_error(message);
    }
  }
  std::mt19937 random(7);
  std::normal_distribution<double> normal;
  const MatrixXd probes = MatrixXd::NullaryExpr(k, 4, [&]() { return normal(random); });
  const MatrixXd defect = product_tn(pairs.vectors, product_nn(pairs.vectors, probes)) - probes;
  if (!(defect.cwiseAbs().maxCoeff() <= 1e-10 * probes.cwiseAbs().maxCoeff() * std::sqrt(double(k))))
    throw std::runtime_error("spectrum: the eigenvectors lost M-orthonormality");
}

}  // namespace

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
    method = n <= kDenseLimit ? SpectrumMethod::dense : SpectrumMethod::lanczos;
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
  if (method == SpectrumMethod::dense) {
    const auto start = Clock::now();
    pairs = dense_pairs(L, inv_sqrt_mass, k);
    local.iteration_seconds = seconds_since(start);
  } else {
    auto start = Clock::now();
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
    local.iteration_seconds = seconds_since(start);
  }
  check_pairs(L, inv_sqrt_mass, pairs, tolerance);

  Eigenbasis basis;
  basis.eigenvalues = std::move(pairs.values);
  basis.vectors = inv_sqrt_mass.asDiagonal() * pairs.vectors;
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
