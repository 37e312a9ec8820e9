#include "lapmesh/spectrum.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>

#include <Spectra/SymEigsShiftSolver.h>
#include <Eigen/Eigenvalues>

#include "lapmesh/error.h"
#include "spectrum/blas.h"
#include "spectrum/block_krylov_schur.h"
#include "spectrum/eigensolver.h"

// Method.
// Everything runs in mass-scaled coordinates psi = M^(1/2) phi, where the generalised problem
// L phi = lambda M phi becomes the standard symmetric one A psi = lambda psi with
// A = M^(-1/2) L M^(-1/2), and Phi^T M Phi = I becomes Psi^T Psi = I (plain BLAS-3 products).
// The shift-invert operator T = (A - sigma I)^(-1) = M^(1/2) (L - sigma M)^(-1) M^(1/2) has the
// wanted eigenvalues at the top, 1 / (lambda - sigma); L - sigma M is symmetric positive definite
// for sigma < 0 and is factorised once (CHOLMOD supernodal LL^T, Eigen's SimplicialLDLT when
// CHOLMOD fails). The operators and subspace steps the methods share are in eigensolver.h.
//
// The shift: sigma = -2 pi / area, half of Weyl's estimate 4 pi / area of the first non-zero
// eigenvalue (area = sum of M; for the graph Laplacian it is n). A fixed tiny shift makes
// L - sigma M nearly singular on meshes of small area: on stanford-bunny.obj (area 0.057)
// sigma = -1e-8 gave eigenvalues off by 1e-2; a shift on the spectrum's own scale keeps the
// factor well conditioned whatever the units.
//
// Block Krylov-Schur (SpectrumMethod::block, the default past the dense limit; the class
// BlockKrylovSchur in block_krylov_schur.h): thick-restart block Lanczos on T with locking. The
// basis V (m columns) grows by blocks of b vectors, each one solve with b right-hand sides
// (sparse_cholesky.h), and keeps the Krylov relation T V = V H + V_next E, so every Ritz residual
// is ||E y|| and costs no vector operation. At a restart the best half of the Ritz vectors is kept
// (H becomes diagonal), and the converged ones at the top are locked: they leave V, so V stays m
// wide however large k is, and the new blocks are kept orthogonal to them.
// A locked vector is T u rather than u (one more smoothing step, read off the Krylov relation:
// no solve), whose residual is smaller by about the ratio of nu's; its leftover residual leaks
// into the later Ritz values, so groups end at a gap, never inside a close pair.
// Orthogonalisation is BLAS-3 (blas.h) and costs about as much as the solves (the breakdown is
// in docs/eigenbasis.md): per block, one pass against the locked vectors and the previous block
// (Lanczos' large terms), then a full pass against V. b = 4 for k <= 100 and 8 above, m ~ 1.25 k
// (64..256): the fastest in a sweep of b over 4..16 and m over 48..320 on a 50k-vertex mesh, also
// once the solves ran two column groups in parallel (docs/eigenbasis.md). Bigger b makes the
// solves cheaper per vector but the Krylov space converges more slowly per solve. From 100,000
// vertices on b = 8 at every k: there the solves and the passes over the basis are memory-bound,
// so a block of 8 costs about what a block of 4 does (krylov_shape).
// Clusters: a Ritz pair is only locked when all above it (in nu) converged too and it is not
// among the last b (whose space is the least complete), and the run goes on past k until a
// strictly larger eigenvalue is locked, so a cluster cut by k is complete.
// Against one Spectra run (SpectrumMethod::lanczos, kept for comparison): its Krylov space must
// hold all k wanted vectors at once, and each Lanczos step re-orthogonalises against it one vector
// at a time (BLAS-2, bound by memory), which makes it several times slower than the block method
// once k is in the hundreds (docs/eigenbasis.md). Both use the one definite shift; moving the
// shift band by band (Vallet & Levy) would need indefinite factorisations of L - sigma M
// (simplicial LDL^T, no BLAS-3) and pays off only once the orthogonalisation against thousands
// of locked vectors dominates.
// Dense: meshes up to kDenseLimit vertices get the exact dense eigendecomposition.
// Crossovers: dense up to 1,000 vertices (O(n^3), still cheap there), block above it at every k;
// the block method beat one Spectra run at every k measured, so Spectra is never chosen
// automatically. Bands with moving shifts would be the next method once k reaches the thousands
// (with one shift, k = 1000 on 100k vertices is within its target: docs/eigenbasis.md).

namespace lapmesh {
namespace {

using Clock = SpectrumClock;
using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using SparseMatrix = Eigen::SparseMatrix<double>;

constexpr int kDenseLimit = 1000;  // automatic dense solve up to this many vertices (the crossover)
constexpr int kDenseMax = 4000;    // beyond this, even a requested dense solve is refused (O(n^3))
// sigma = kShiftTimesArea / area: half of Weyl's estimate 4 pi / area of the first non-zero
// eigenvalue (see the method notes).
constexpr double kShiftTimesArea = -2.0 * std::numbers::pi;
constexpr double kCheckTolerance = 1e-6;  // the final check on every returned pair (A-residual)
// The final check's bound on |Psi^T Psi - I| (spectrum.h promises M-orthonormality to it).
constexpr double kOrthonormalityTolerance = 1e-10;
// Random probes of Psi^T Psi - I: a few suffice to catch any column that lost orthogonality.
constexpr Index kOrthonormalityProbes = 4;
constexpr unsigned kProbeSeed = 7;  // fixed: the check is reproducible

// Spectra's run (SpectrumMethod::lanczos). Pairs past k: max(kLanczosMinMargin, k /
// kLanczosMarginDivisor), so that a cluster cut by k is complete in the answer.
constexpr int kLanczosMinMargin = 8, kLanczosMarginDivisor = 10;
// Its Krylov space: ncv = max(2 wanted + 1, wanted + kLanczosMinExtra) columns (Spectra asks
// for ncv > nev and recommends ncv >= 2 nev; the floor helps small k).
constexpr Index kLanczosMinExtra = 20;
// Restarts before giving up: far more than a run that converges needs.
constexpr int kLanczosMaxRestarts = 1000;
// Expected operator applications per Krylov column, for the progress fraction only.
constexpr double kLanczosApplicationsPerColumn = 3.0;
// The two orthonormalisation passes on Spectra's vectors: relative to the largest squared
// column norm first, then on the nearly orthonormal result (see lanczos_pairs).
constexpr double kLanczosFirstDrop = 1e-18, kLanczosSecondDrop = 1e-3;

// On the complement of the null space (A projected, P A P: the null space's eigenvalues become 0
// exactly and its vectors are replaced by NullSpace's), so the zero pairs are the same whatever
// the method. k pairs and the rest of the k-th's cluster.
ScaledPairs dense_pairs(const SparseMatrix& L, const VectorXd& inv_sqrt_mass, int k,
                        const NullSpace& null, double scale) {
  MatrixXd A = inv_sqrt_mass.asDiagonal() * MatrixXd(L) * inv_sqrt_mass.asDiagonal();
  null.project_out(A);
  A.transposeInPlace();
  null.project_out(A);
  A = 0.5 * (A + A.transpose()).eval();
  Eigen::SelfAdjointEigenSolver<MatrixXd> solver(A);
  if (solver.info() != Eigen::Success) throw SolverError("spectrum: dense solve failed");
  // The projected A has C exact null directions (up to rounding) and the rest: the C smallest
  // are those, replaced by NullSpace's exact vectors.
  const Index zeros = null.count(), n = A.rows();
  VectorXd values = solver.eigenvalues();
  values.head(zeros).setZero();
  const Index count = cluster_end(values, k, n, scale);
  ScaledPairs pairs{values.head(count), solver.eigenvectors().leftCols(count)};
  null.write(pairs.vectors.leftCols(std::min<Index>(zeros, count)));
  return pairs;
}

// The first k of the null space's pairs (k <= its dimension): no solve at all.
ScaledPairs null_pairs(const NullSpace& null, Index n, int k) {
  ScaledPairs pairs{VectorXd::Zero(k), MatrixXd(n, k)};
  null.write(pairs.vectors);
  return pairs;
}

// Spectra's operator interface over ShiftInvert, counting applications for progress and
// checking the cancellation flag on each.
class SpectraShiftInvertOp {
 public:
  using Scalar = double;
  SpectraShiftInvertOp(const ShiftInvert& op, const NullSpace& null, const SpectrumOptions& options,
                       double expected)
      : op_(op), null_(null), options_(options), expected_(expected) {}
  Index rows() const { return op_.size(); }
  Index cols() const { return op_.size(); }
  void set_shift(double) {}  // the factor is built for the solver's sigma beforehand
  void perform_op(const double* x_in, double* y_out) const {
    check_cancel(options_);
    // P T P: the null space's nu become 0, so Lanczos finds only the non-zero eigenvalues.
    VectorXd x = Eigen::Map<const VectorXd>(x_in, rows());
    null_.project_out(x);
    Eigen::Map<VectorXd> y(y_out, rows());
    y = op_.apply(x);
    null_.project_out(y);
    report_progress(options_, ++applications_ / expected_);
  }

 private:
  const ShiftInvert& op_;
  const NullSpace& null_;
  const SpectrumOptions& options_;
  double expected_;
  mutable double applications_ = 0;
};

// Spectra's vectors are eigenvectors of T to its tolerance; one more application of T and a
// Rayleigh-Ritz step give them small A-residuals too.
// The null space is projected out (SpectraShiftInvertOp) and its pairs put first: `wanted`
// non-zero pairs follow the null space's.
ScaledPairs lanczos_pairs(const SparseMatrix& L, const VectorXd& inv_sqrt_mass,
                          const ShiftInvert& op, double sigma, int wanted, const NullSpace& null,
                          const SpectrumOptions& options) {
  const Index n = op.size();
  const Index ncv =
      std::min<Index>(n - null.count(), std::max<Index>(2 * wanted + 1, wanted + kLanczosMinExtra));
  SpectraShiftInvertOp spectra_op(op, null, options,
                                  kLanczosApplicationsPerColumn * static_cast<double>(ncv));
  Spectra::SymEigsShiftSolver<SpectraShiftInvertOp> solver(spectra_op, wanted, ncv, sigma);
  solver.init();
  solver.compute(Spectra::SortRule::LargestMagn, kLanczosMaxRestarts, kResidualTolerance,
                 Spectra::SortRule::SmallestAlge);
  if (solver.info() != Spectra::CompInfo::Successful)
    throw SolverError("spectrum: Lanczos did not converge");
  MatrixXd W = op.apply(solver.eigenvectors());
  null.project_out(W);
  // Twice: the Gram-matrix route leaves errors of cond(W)^2 eps, which a second pass on the
  // nearly orthonormal result removes.
  const Index count = W.cols();
  const double scale = W.colwise().squaredNorm().maxCoeff();
  MatrixXd unused, scratch(W.rows(), count);
  if (orthonormal_range(W, kLanczosFirstDrop * scale, unused, scratch) != count ||
      orthonormal_range(W, kLanczosSecondDrop, unused, scratch) != count)
    throw SolverError("spectrum: converged vectors collapsed");
  const Index zeros = null.count();
  ScaledPairs pairs;
  pairs.vectors.resize(W.rows(), zeros + count);
  null.write(pairs.vectors.leftCols(zeros));
  pairs.values.resize(zeros + count);
  pairs.values.head(zeros).setZero();
  pairs.values.tail(count) = rayleigh_ritz(L, inv_sqrt_mass, W, scratch);
  pairs.vectors.rightCols(count) = W;
  return pairs;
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
    apply_scaled_laplacian(L, inv_sqrt_mass, pairs.vectors.middleCols(first, count),
                           applied.leftCols(count));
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
  std::mt19937 random(kProbeSeed);
  std::normal_distribution<double> normal;
  const MatrixXd probes =
      MatrixXd::NullaryExpr(k, kOrthonormalityProbes, [&]() { return normal(random); });
  const MatrixXd defect = product_tn(pairs.vectors, product_nn(pairs.vectors, probes)) - probes;
  if (!(defect.cwiseAbs().maxCoeff() <=
        kOrthonormalityTolerance * probes.cwiseAbs().maxCoeff() * std::sqrt(double(k))))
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
                       " has no area (every triangle around it is degenerate); the robust "
                       "Laplacian (laplacian \"robust\") gives every vertex an area");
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
  const double sigma = kShiftTimesArea / area;
  const ResidualTolerance tolerance(L, inv_sqrt_mass, sigma);
  SpectrumTimings local;
  report_progress(options, 0.0);
  check_cancel(options);
  ScaledPairs pairs;
  // "iterations" is everything after the factorisation, the final checks included.
  auto start = Clock::now();
  const NullSpace null(L, mass);
  if (k <= null.count()) {
    pairs = null_pairs(null, n, k);
  } else if (method == SpectrumMethod::dense) {
    pairs = dense_pairs(L, inv_sqrt_mass, k, null, tolerance.spectrum_scale());
  } else {
    const ShiftInvert op(L, mass, sigma);
    local.factorization_seconds = seconds_since(start);
    check_cancel(options);
    start = Clock::now();
    if (method == SpectrumMethod::lanczos) {
      // A margin past k, so that a cluster cut by k is complete in the answer (within it).
      const int nonzero = k - static_cast<int>(null.count());
      const int wanted =
          std::min<int>(static_cast<int>(n / 2),
                        nonzero + std::max(kLanczosMinMargin, nonzero / kLanczosMarginDivisor));
      pairs = lanczos_pairs(L, inv_sqrt_mass, op, sigma, wanted, null, options);
      const Index count =
          cluster_end(pairs.values, k, pairs.values.size() - 1, tolerance.spectrum_scale());
      pairs.values.conservativeResize(count);
      pairs.vectors.conservativeResize(Eigen::NoChange, count);
    } else {
      BlockKrylovSchur solver(L, inv_sqrt_mass, op, sigma, tolerance, k, null, options);
      pairs = solver.run();
      const SpectrumTimings& split = solver.split();
      local.solve_seconds = split.solve_seconds;
      local.orthogonalization_seconds = split.orthogonalization_seconds;
      local.ritz_seconds = split.ritz_seconds;
      local.lock_seconds = split.lock_seconds;
      local.restart_seconds = split.restart_seconds;
      local.vectors_solved = split.vectors_solved;
      local.cycles = split.cycles;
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
    const double assembly = timings->assembly_seconds;
    *timings = local;
    timings->assembly_seconds = assembly;
  }
  report_progress(options, 1.0);
  return basis;
}

Eigenbasis compute_eigenbasis(const LaplaceOperators& operators, LaplacianKind laplacian_kind,
                              MassKind mass_kind, const SpectrumOptions& options,
                              SpectrumTimings* timings) {
  Eigenbasis basis = compute_eigenbasis(operators.laplacian, operators.mass, options, timings);
  basis.laplacian = laplacian_kind;
  basis.mass_kind = mass_kind_used(laplacian_kind, mass_kind);
  return basis;
}

Eigenbasis compute_eigenbasis(const Mesh& mesh, LaplacianKind laplacian_kind, MassKind mass_kind,
                              const SpectrumOptions& options, SpectrumTimings* timings) {
  const auto start = Clock::now();
  const LaplaceOperators ops =
      laplace_operators(laplacian_kind, mass_kind, mesh.positions, mesh.triangles);
  const double assembly = seconds_since(start);
  Eigenbasis basis = compute_eigenbasis(ops, laplacian_kind, mass_kind, options, timings);
  if (timings) timings->assembly_seconds = assembly;
  return basis;
}

Eigen::VectorXd Eigenbasis::vector(int i) const {
  if (precision() == BasisPrecision::float32) return vectors_float32.col(i).cast<double>();
  return vectors.col(i);
}

Eigenbasis with_precision(Eigenbasis basis, BasisPrecision precision) {
  if (basis.precision() == precision) return basis;
  if (precision == BasisPrecision::float32) {
    basis.vectors_float32 = basis.vectors.cast<float>();
    basis.vectors = Eigen::MatrixXd();
  } else {
    basis.vectors = basis.vectors_float32.cast<double>();
    basis.vectors_float32 = Eigen::MatrixXf();
  }
  return basis;
}

void keep_first_pairs(Eigenbasis& basis, int pairs) {
  basis.eigenvalues.conservativeResize(pairs);
  if (basis.precision() == BasisPrecision::float32)
    basis.vectors_float32.conservativeResize(Eigen::NoChange, pairs);
  else
    basis.vectors.conservativeResize(Eigen::NoChange, pairs);
}

}  // namespace lapmesh
