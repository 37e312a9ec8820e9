#pragma once
// Block Krylov-Schur (thick-restart block Lanczos) on the shift-invert operator T with locking:
// SpectrumMethod::block. The method and the reasons for its choices are in the notes at the top
// of spectrum.cpp; the iteration's invariants are stated on the class.
#include <random>
#include <utility>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "lapmesh/spectrum.h"
#include "spectrum/eigensolver.h"

namespace lapmesh {

// The k smallest eigenpairs of A, found as the largest of T (nu = 1 / (lambda - sigma)), in
// scaled coordinates. One object per computation: construct, then run() once.
//
// Invariant of the iteration: T V = V H + V_next E, with V = basis_.leftCols(cols_) orthonormal
// to rounding and orthogonal to the locked pairs up to their residual couplings (every second
// block skips the passes over the locked pairs and the older blocks; V_next after a restart and
// the group to lock do not), H = V^T T V
// (H_.topLeftCorner(cols_, cols_)), and the next block V_next = the b columns after V, E =
// H_.block(cols_, 0, b, cols_); E couples V_next to V's last block only (after a new block) or to
// all of V (after a restart). The locked pairs (locked_.leftCols(nlocked_)) are orthonormal Ritz
// vectors of A, in groups of ascending values.
//
// One cycle: extend() grows V to m columns; ritz() gives the Ritz pairs of H and their residual
// couplings; choose_group() the converged group to lock; then restart_vectors() forms the kept
// Ritz vectors and the group's T u in one product, lock() locks the group, and restart() makes
// the kept vectors the new V.
class BlockKrylovSchur {
 public:
  BlockKrylovSchur(const Eigen::SparseMatrix<double>& L, const Eigen::VectorXd& inv_sqrt_mass,
                   const ShiftInvert& op, double sigma, const ResidualTolerance& tolerance, int k,
                   const NullSpace& null, const SpectrumOptions& options);
  BlockKrylovSchur(const BlockKrylovSchur&) = delete;
  BlockKrylovSchur& operator=(const BlockKrylovSchur&) = delete;

  // The k pairs, ascending, and the rest of the k-th's cluster of equal eigenvalues; the first
  // null.count() are the null space's (eigenvalue 0, NullSpace's vectors), never iterated for.
  // Throws SolverError (no convergence, collapsed vectors, a cluster filling R^n), Cancelled, or
  // what options.locked_pairs throws.
  ScaledPairs run();
  // The split of run()'s time (SpectrumTimings' solve_seconds .. restart_seconds).
  const SpectrumTimings& split() const { return split_; }

 private:
  // The Rayleigh-Ritz step on H: Ritz values of T largest first, their coefficient vectors Y
  // in V, and E Y, whose column norms are the Ritz residuals.
  struct RitzPairs {
    Eigen::VectorXd nu;
    Eigen::MatrixXd Y;
    Eigen::MatrixXd coupling;
  };

  std::pair<Eigen::Index, Eigen::MatrixXd> orthonormalize_into_basis(Eigen::Index cols,
                                                                     Eigen::Index count,
                                                                     Eigen::MatrixXd& coefficients,
                                                                     Eigen::Index first, bool full);
  Eigen::MatrixXd set_next_block(Eigen::Index cols, Eigen::Index count,
                                 Eigen::MatrixXd& coefficients, Eigen::Index first, bool full);
  void extend();
  RitzPairs ritz() const;
  Eigen::Index choose_group(const RitzPairs& ritz) const;
  void restart_vectors(const RitzPairs& ritz, Eigen::Index accepted, Eigen::Index keep);
  void lock(const RitzPairs& ritz, Eigen::Index accepted);
  void restart(const RitzPairs& ritz, Eigen::Index accepted, Eigen::Index keep);
  bool done() const;
  void grow_capacity();
  void publish_locked();
  ScaledPairs sorted_result();

  const Eigen::SparseMatrix<double>& L_;
  const Eigen::VectorXd& inv_sqrt_mass_;
  const ShiftInvert& op_;
  const SpectrumOptions& options_;
  const NullSpace& null_;  // its vectors are the first locked pairs
  const int k_;
  const Eigen::Index n_;
  const KrylovShape shape_;
  const Eigen::Index b_, m_;
  Eigen::Index capacity_;     // columns for locked pairs: k and a cluster past it
  const double nu_max_;       // ||T||: the eigenvalues lambda are >= 0
  const double scale_floor_;  // the spectrum's scale, for telling equal eigenvalues apart

  Eigen::MatrixXd locked_;  // n x capacity; the first nlocked_ columns are locked pairs
  Eigen::VectorXd locked_values_;
  Eigen::Index nlocked_ = 0;

  std::mt19937 random_;
  std::normal_distribution<double> normal_;
  Eigen::MatrixXd basis_;  // n x (m + b): V and V_next; at a restart, T u and V y first
  Eigen::MatrixXd block_, block_scratch_;  // n x b: the block being orthonormalised, its scratch
  Eigen::MatrixXd H_;                      // (m + b) x (m + b): H and E
  Eigen::MatrixXd coefficients_;           // V coefficients of the last block orthonormalised
  Eigen::Index cols_ = 0;                  // basis columns in V; the next block follows them
  Eigen::Index restart_columns_ = 0;       // kept Ritz vectors: the first new block couples to all
  int stalled_cycles_ = 0;
  SpectrumTimings split_;

  // publish_locked's throttle (see SpectrumOptions::locked_pairs).
  Eigen::Index published_ = 0;
  SpectrumClock::time_point last_published_;
  double publish_seconds_ = 0;
};

}  // namespace lapmesh
