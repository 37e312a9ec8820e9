#pragma once
// What the eigensolvers of spectrum.cpp and block_krylov_schur.cpp share: the problem in
// mass-scaled coordinates (A = M^(-1/2) L M^(-1/2) and its shift-invert T), the residual
// tolerance, and two subspace steps (an orthonormal basis of a range, Rayleigh-Ritz with A).
// See the method notes at the top of spectrum.cpp.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "lapmesh/error.h"
#include "lapmesh/spectrum.h"
#include "spectrum/sparse_cholesky.h"

namespace lapmesh {

using SpectrumClock = std::chrono::steady_clock;

inline double seconds_since(SpectrumClock::time_point start) {
  return std::chrono::duration<double>(SpectrumClock::now() - start).count();
}

inline void check_cancel(const SpectrumOptions& options) {
  if (options.cancel && options.cancel->load(std::memory_order_relaxed)) throw Cancelled();
}

inline void report_progress(const SpectrumOptions& options, double fraction) {
  if (options.progress) options.progress(std::clamp(fraction, 0.0, 1.0));
}

// Convergence of a Ritz pair of T: ||T u - nu u|| <= kResidualTolerance nu.
constexpr double kResidualTolerance = 1e-8;

// What a residual ||A u - theta u|| can be trusted to: relative to the spectrum's scale (|theta|,
// or |sigma| for the zero eigenvalues), but never below the rounding error of applying A itself,
// which is ~eps ||A|| (Gershgorin bound): meshes with tiny areas make A's entries huge.
class ResidualTolerance {
 public:
  ResidualTolerance(const Eigen::SparseMatrix<double>& L, const Eigen::VectorXd& inv_sqrt_mass,
                    double sigma);
  double operator()(double theta, double relative) const {
    return relative * std::max(std::abs(theta), spectrum_scale_) + rounding_;
  }
  double spectrum_scale() const { return spectrum_scale_; }

 private:
  double spectrum_scale_;
  double rounding_ = 0;
};

// Y = A X with A = M^(-1/2) L M^(-1/2); columns in parallel.
void apply_scaled_laplacian(const Eigen::SparseMatrix<double>& L,
                            const Eigen::VectorXd& inv_sqrt_mass,
                            const Eigen::Ref<const Eigen::MatrixXd>& X,
                            Eigen::Ref<Eigen::MatrixXd> Y);

// T = M^(1/2) (L - sigma M)^(-1) M^(1/2), factorised once (CHOLMOD LL^T; Eigen's SimplicialLDLT
// when CHOLMOD finds a pivot <= 0). Throws SolverError when neither factorises.
class ShiftInvert {
 public:
  ShiftInvert(const Eigen::SparseMatrix<double>& L, const Eigen::VectorXd& mass, double sigma);
  ShiftInvert(const ShiftInvert&) = delete;
  ShiftInvert& operator=(const ShiftInvert&) = delete;

  // Y = T X (Y may not alias X).
  void apply(const Eigen::Ref<const Eigen::MatrixXd>& X, Eigen::Ref<Eigen::MatrixXd> Y) const;
  Eigen::MatrixXd apply(const Eigen::Ref<const Eigen::MatrixXd>& X) const {
    Eigen::MatrixXd Y(X.rows(), X.cols());
    apply(X, Y);
    return Y;
  }
  Eigen::Index size() const { return sqrt_mass_.size(); }

 private:
  Eigen::VectorXd sqrt_mass_;
  std::unique_ptr<SparseCholesky> cholesky_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> ldlt_;
};

// The null space of L, known in closed form: L 1_c = 0 for the indicator 1_c of each connected
// component c of L's graph (its non-zero off-diagonal entries), so a mesh of C components has C
// zero eigenvalues. In scaled coordinates the M-normalised indicators are psi_c = M^(1/2) 1_c /
// sqrt(area_c), orthonormal (disjoint supports). Components are numbered by their lowest vertex,
// so the basis is the same for the same L.
class NullSpace {
 public:
  NullSpace(const Eigen::SparseMatrix<double>& L, const Eigen::VectorXd& mass);
  Eigen::Index count() const { return count_; }
  // The first out.cols() vectors psi_c (scaled coordinates) into `out` (n rows).
  void write(Eigen::Ref<Eigen::MatrixXd> out) const;
  // X -= Psi (Psi^T X) for all C vectors at once, O(n) per column whatever C is.
  void project_out(Eigen::Ref<Eigen::MatrixXd> X) const;

 private:
  Eigen::Index count_ = 0;
  std::vector<int> component_;  // per vertex
  Eigen::VectorXd value_;       // per vertex: psi_c's entry there, sqrt(m_v / area_c)
};

// Relative gap below which eigenvalues count as equal (one cluster): a cluster that k cuts is
// returned whole.
constexpr double kClusterTolerance = 1e-6;

// The end of the cluster of values[k - 1] (ascending values, `available` of them): the first
// index from k on whose value is more than kClusterTolerance x max(|values[k - 1]|, scale)
// above it, or `available`.
inline Eigen::Index cluster_end(const Eigen::VectorXd& values, Eigen::Index k,
                                Eigen::Index available, double scale) {
  const double last = values[k - 1];
  Eigen::Index end = k;
  while (end < available &&
         values[end] - last <= kClusterTolerance * std::max(std::abs(last), scale))
    ++end;
  return end;
}

// Eigenpairs in scaled coordinates, ascending.
struct ScaledPairs {
  Eigen::VectorXd values;
  Eigen::MatrixXd vectors;  // Psi, orthonormal
};

// Orthonormal basis of the range of W through the eigendecomposition of its Gram matrix,
// dropping directions whose squared size is below `floor`: W = Q R up to them. Q goes to W's
// leading columns (the rest is left unspecified); returns its column count, the rank. `scratch`
// (as large as W, not aliasing it) takes the product before it is copied back.
Eigen::Index orthonormal_range(Eigen::Ref<Eigen::MatrixXd> W, double floor, Eigen::MatrixXd& R,
                               Eigen::Ref<Eigen::MatrixXd> scratch);

// Rayleigh-Ritz with A on span(W), W orthonormal and close to an invariant subspace: the Ritz
// values ascending, and the Ritz vectors (rotated within clusters as A wants) in place of W.
// `scratch` is as large as W and may not alias it.
Eigen::VectorXd rayleigh_ritz(const Eigen::SparseMatrix<double>& L,
                              const Eigen::VectorXd& inv_sqrt_mass, Eigen::Ref<Eigen::MatrixXd> W,
                              Eigen::Ref<Eigen::MatrixXd> scratch);

}  // namespace lapmesh
