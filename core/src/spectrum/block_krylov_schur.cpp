#include "spectrum/block_krylov_schur.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "lapmesh/error.h"
#include "platform/memory.h"
#include "spectrum/blas.h"
#include "spectrum/permutation.h"

namespace lapmesh {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// Block sizes: kSmallBlock vectors per solve up to k = kSmallBlockMaxK on meshes of fewer than
// kLargeBlockMinVertices vertices, kLargeBlock otherwise. A bigger block makes the solves and the
// passes over the basis cheaper per vector (each streams its matrix once per block) but the
// Krylov space converges more slowly per solve; these were the fastest in a sweep of b over
// 4..16 on a 50k-vertex test mesh (docs/performance.md), also once the solves ran in parallel.
// On larger meshes the factor and the basis no longer fit in the caches and both streams are
// memory-bound, so a block of 8 costs about what a block of 4 does and the extra vectors are paid
// for (docs/eigenbasis.md: the block size on large meshes). The rule goes by n, not by the
// factor's size, so the service can size a job's memory before it runs (spectrum_job_bytes).
constexpr Index kSmallBlock = 4, kLargeBlock = 8;
constexpr int kSmallBlockMaxK = 100;
constexpr Index kLargeBlockMinVertices = 100'000;
// The basis: m = k + k / 4 columns, within [kMinBasis, kMaxBasis]. A smaller basis costs less
// per cycle and needs more cycles; a quarter more than k was the fastest in a sweep of m over
// 48..320 (docs/performance.md). The cap keeps a cycle's dense work bounded at large k: the
// locked pairs leave the basis, so it need not hold all k at once.
constexpr Index kMinBasis = 64, kMaxBasis = 256;
// The basis holds at least this many blocks: the last one is not trusted (its space is the
// least complete), and a restart keeps about half.
constexpr Index kMinBlocksInBasis = 3;
// Room for locked pairs past k, in blocks: a cluster of equal eigenvalues cut by k is completed
// before the run ends; a longer cluster grows the room by as much again.
constexpr Index kClusterBlocks = 2;
// Cycles in a row that lock nothing before the iteration is declared stuck: a generous bound
// that only ends runs which have stopped making progress.
constexpr int kMaxStalledCycles = 100;
// Times fresh random directions are tried when an extension falls short of a full block (an
// invariant subspace was found); each try orthogonalises against everything, so one normally
// suffices.
constexpr int kMaxFillAttempts = 4;
// Orthonormalisation of a new block (squared sizes). First pass: relative to the block's
// largest squared column norm, a direction that keeps only 1e-10 of its size after the
// projection is in the space already and is dropped. Second pass, on unit columns: one that
// loses all but 1e-2 of its length again was (the first pass left only rounding errors).
constexpr double kFirstPassDrop = 1e-20;
constexpr double kSecondPassDrop = 1e-4;
// A block without the full passes (only the last two blocks) takes a single pass when no column
// fell below this fraction of its length in it (the test of Daniel, Gragg, Kaufman and Stewart,
// looser than their 1/sqrt(2)): one classical Gram-Schmidt pass leaves about eps times the
// length ratio along the columns it projected on, at most 10 eps, far below the
// residual-sized components such a block keeps along older blocks anyway.
constexpr double kOnePassRatio = 0.1;
// A group to lock is T u ~ nu u for orthonormal Ritz vectors u, so its Gram matrix has
// eigenvalues ~ nu^2 >= nu_min^2 (nu_min the group's smallest): one below kLockDrop nu_min^2 (a
// direction under 1e-2 nu_min) means the group collapsed.
constexpr double kLockDrop = 1e-4;
// The block method also allows ||T u - nu u|| up to kSolveNoise ||T||: the solves carry errors of
// about cond(L - sigma M) eps relative to ||T||, which on nefertiti.obj stalled the residuals of
// pairs past the 100th at ~1.5e-8 nu (nu is ~200 times below ||T|| there). The A-residuals stay
// well inside the final check: ~(1e-8 + 1e-10 ||T|| / nu), 1e-7 at the 1000th pair.
constexpr double kSolveNoise = 1e-10;
// A new block is orthogonalised against the locked pairs and the whole basis once in this many
// blocks (and always at a restart, for random fill directions and the group to lock); the
// others only against the last blocks (orthonormalize_into_basis).
constexpr Index kLockedPassInterval = 2;
// A group ends at the widest relative gap among its last 1 / kGapWindow (see choose_group).
constexpr Index kGapWindow = 4;
// Publishing the locked pairs (a copy of n x count and the caller's work) waits at least this
// many times as long as the last publication took, so it stays a small fraction of the run.
constexpr double kPublishCostFactor = 10;
// The random start: fixed, so a run is reproducible.
constexpr unsigned kRandomSeed = 12345;

// Adds the seconds from its construction to its destruction to `total`.
class AddSeconds {
 public:
  explicit AddSeconds(double& total) : total_(total), start_(SpectrumClock::now()) {}
  ~AddSeconds() { total_ += seconds_since(start_); }
  AddSeconds(const AddSeconds&) = delete;
  AddSeconds& operator=(const AddSeconds&) = delete;

 private:
  double& total_;
  SpectrumClock::time_point start_;
};

}  // namespace

KrylovShape krylov_shape(int k, int basis_size, Index n) {
  KrylovShape shape;
  shape.block = k <= kSmallBlockMaxK && n < kLargeBlockMinVertices ? kSmallBlock : kLargeBlock;
  Index m = basis_size > 0 ? basis_size : std::clamp<Index>(k + k / 4, kMinBasis, kMaxBasis);
  // The basis, the next block and the locked pairs (k and a cluster past it) must fit in R^n.
  m = std::min(m, n - k - (kClusterBlocks + 1) * shape.block);
  while (shape.block > 1 && m < kMinBlocksInBasis * shape.block) shape.block /= 2;
  shape.basis = std::max<Index>(kMinBlocksInBasis * shape.block, m / shape.block * shape.block);
  shape.kept = shape.basis / 2;
  return shape;
}

BlockKrylovSchur::BlockKrylovSchur(const Eigen::SparseMatrix<double>& L,
                                   const VectorXd& inv_sqrt_mass, const ShiftInvert& op,
                                   double sigma, const ResidualTolerance& tolerance, int k,
                                   const NullSpace& null, const SpectrumOptions& options)
    : L_(L),
      inv_sqrt_mass_(inv_sqrt_mass),
      op_(op),
      options_(options),
      null_(null),
      k_(k),
      n_(op.size()),
      shape_(krylov_shape(k, options.basis_size, n_)),
      b_(shape_.block),
      m_(shape_.basis),
      capacity_(std::min<Index>(n_, k + kClusterBlocks * b_)),
      nu_max_(1.0 / -sigma),
      scale_floor_(tolerance.spectrum_scale()),
      locked_(n_, capacity_),
      locked_values_(capacity_),
      random_(kRandomSeed) {
  advise_huge_pages(locked_);
  basis_.resize(n_, m_ + b_);
  block_.resize(n_, b_);
  block_scratch_.resize(n_, b_);
  advise_huge_pages(basis_);
  H_ = MatrixXd::Zero(m_ + b_, m_ + b_);
  // The null space is known: locked from the start, the Krylov space is kept orthogonal to it.
  nlocked_ = std::min<Index>(null.count(), capacity_);
  null.write(locked_.leftCols(nlocked_));
  locked_values_.head(nlocked_).setZero();
}

// Room for a cluster longer than kClusterBlocks blocks: as much again, while the locked pairs,
// the basis and the next block fit in R^n.
void BlockKrylovSchur::grow_capacity() {
  const Index grown = capacity_ + kClusterBlocks * b_;
  if (grown + m_ + b_ > n_)
    throw SolverError("spectrum: a cluster of equal eigenvalues at k = " + std::to_string(k_) +
                      " leaves no room for the Krylov space on " + std::to_string(n_) +
                      " vertices");
  locked_.conservativeResize(Eigen::NoChange, grown);
  locked_values_.conservativeResize(grown);
  advise_huge_pages(locked_);
  capacity_ = grown;
}

// Orthonormalises block_'s leading `count` columns against the locked pairs and the first `cols`
// basis vectors and stores them as basis columns from `cols` on; returns how many it stored
// and R, with block_in = V coefficients + basis_new R (the Krylov relation's new entries).
// Classical Gram-Schmidt (BLAS-3) in two passes, each followed by an orthonormalisation. The
// first pass may be restricted to the columns from `first` on, where a Lanczos step's large
// components lie (older blocks only carry rounding errors, which the second, full pass
// removes): half the flops of two full passes, as accurate. The locked pairs are eigenvectors:
// T v for v orthogonal to them has only residual-sized components along them, no
// cancellation, so one pass suffices for them, provided it comes after the first basis pass.
// Without `full` (every second Lanczos block) the locked pass is left out and the second basis
// pass is restricted like the first. T v for v orthogonal to the locked pairs U has only U's
// residual couplings R_U^T v along them (T U = U N + R_U), and along V's older blocks only
// rounding errors, so such a block carries components of those sizes, and the next block, T of
// it, takes them back out in its own full passes (the Krylov relation holds for the vectors as
// they are). That halves the passes over the locked pairs and the whole basis, most of the
// orthogonalisation. Such a block also skips its second pass when the first removed less than
// kOnePassRatio of any column: the block is T v less its large Lanczos terms, with no
// cancellation to repair.
std::pair<Index, MatrixXd> BlockKrylovSchur::orthonormalize_into_basis(Index cols, Index count,
                                                                       MatrixXd& coefficients,
                                                                       Index first, bool full) {
  const AddSeconds timer(split_.orthogonalization_seconds);
  auto target = block_.leftCols(count);
  // No columns (the first block is all fresh directions): nothing to scale by.
  const double scale = count > 0 ? target.colwise().squaredNorm().maxCoeff() : 0.0;
  coefficients = MatrixXd::Zero(cols, count);
  MatrixXd total_R = MatrixXd::Identity(count, count);
  Index rank = count;
  for (int pass = 0; pass < 2 && rank > 0; ++pass) {
    auto current = block_.leftCols(rank);
    const Index from = pass == 0 || !full ? first : 0;
    const bool may_stop = !full && pass == 0;
    const Eigen::RowVectorXd before = may_stop ? current.colwise().norm() : Eigen::RowVectorXd();
    if (cols > from) {
      const auto against = basis_.middleCols(from, cols - from);
      const MatrixXd c = product_tn(against, current);
      gemm(false, against, c, -1.0, 1.0, current);
      coefficients.bottomRows(cols - from) += c * total_R;
    }
    // After the basis, never before it: V carries rounding-sized components along the locked
    // pairs, and subtracting V's large Lanczos terms copies them into the block. With the locked
    // pass first nothing removed them, and they grew from block to block like a Lanczos
    // recurrence evaluated at nu = 0 (fastest when k is a large fraction of n) until the locked
    // pairs lost orthogonality (spot.obj at k = 400).
    if (full && nlocked_ > 0 && pass == 0)
      gemm(false, locked_.leftCols(nlocked_), product_tn(locked_.leftCols(nlocked_), current), -1.0,
           1.0, current);
    // The null space is T's top (nu = 1 / -sigma): what rounding leaves along it after the first
    // pass grows most when a later pass shrinks the block, so it is projected out in the last
    // pass, whichever that is (O(n) a column).
    const bool last =
        pass == 1 ||
        (may_stop && (current.colwise().norm().array() >= kOnePassRatio * before.array()).all());
    if (last) null_.project_out(current);
    MatrixXd R;
    rank = orthonormal_range(current, pass == 0 ? kFirstPassDrop * scale : kSecondPassDrop, R,
                             block_scratch_.leftCols(rank));
    total_R = (R * total_R).eval();
    if (last) break;
  }
  basis_.middleCols(cols, rank) = block_.leftCols(rank);
  return {rank, total_R};
}

// Makes basis columns [cols, cols + b) the next block from block_'s leading `count` columns,
// filling up with fresh random directions where they fall short (an invariant subspace was
// found). Fresh directions have been through T twice: a raw random vector's rough part would
// spoil the A-residuals of the Ritz vectors built from it, which are locked as they are.
// Returns R: block_ = V C + V_next R.
MatrixXd BlockKrylovSchur::set_next_block(Index cols, Index count, MatrixXd& coefficients,
                                          Index first, bool full) {
  auto [rank, R] = orthonormalize_into_basis(cols, count, coefficients, first, full);
  MatrixXd coupling = MatrixXd::Zero(b_, count);
  coupling.topRows(rank) = R;
  for (int attempt = 0; rank < b_; ++attempt) {
    if (attempt >= kMaxFillAttempts)
      throw SolverError("spectrum: no directions left to extend the Krylov space");
    const Index missing = b_ - rank;
    {
      const AddSeconds timer(split_.solve_seconds);
      block_.leftCols(missing) = op_.apply(
          op_.apply(MatrixXd::NullaryExpr(n_, missing, [&]() { return normal_(random_); })));
    }
    split_.vectors_solved += 2 * missing;
    MatrixXd unused;
    rank += orthonormalize_into_basis(cols + rank, missing, unused, 0, true).first;
  }
  return coupling;
}

// Extends V block by block up to m columns: W = T V_next, projected on V and V_next, gives H's
// new columns; the remainder is the new next block. A new block couples only to the previous
// one (Lanczos), except the first after a restart, which couples to all kept vectors.
void BlockKrylovSchur::extend() {
  while (cols_ + b_ <= m_) {
    check_cancel(options_);
    {
      const AddSeconds timer(split_.solve_seconds);
      op_.apply(basis_.middleCols(cols_, b_), block_);
    }
    split_.vectors_solved += b_;
    const Index block_in_cycle = (cols_ - restart_columns_) / b_;
    const MatrixXd coupling =
        set_next_block(cols_ + b_, b_, coefficients_, cols_ == restart_columns_ ? 0 : cols_ - b_,
                       block_in_cycle % kLockedPassInterval == kLockedPassInterval - 1);
    H_.block(0, cols_, cols_ + b_, b_) = coefficients_;
    H_.block(cols_, 0, b_, cols_ + b_) = coefficients_.transpose();
    H_.block(cols_, cols_, b_, b_) =
        0.5 * (coefficients_.bottomRows(b_) + coefficients_.bottomRows(b_).transpose());
    H_.block(cols_ + b_, cols_, b_, b_) = coupling;
    cols_ += b_;
  }
}

// Rayleigh-Ritz with T: Ritz values nu = 1 / (lambda - sigma), largest first. The residual of
// the Ritz pair (nu, V y) is V_next E y: its norm is ||E y|| and costs no vector operation.
BlockKrylovSchur::RitzPairs BlockKrylovSchur::ritz() const {
  Eigen::SelfAdjointEigenSolver<MatrixXd> eig(H_.topLeftCorner(cols_, cols_));
  RitzPairs ritz;
  ritz.nu = eig.eigenvalues().reverse();
  ritz.Y = eig.eigenvectors().rowwise().reverse();
  ritz.coupling = H_.block(cols_, 0, b_, cols_) * ritz.Y;  // E Y
  return ritz;
}

// The converged group to lock: the leading Ritz pairs (largest nu) whose residuals are within
// the tolerance, stopping at the first that is not (so a pair is only locked when all above it
// converged too), never among the last block (whose space is the least complete) and never
// more than the locked pairs' capacity leaves room for.
Index BlockKrylovSchur::choose_group(const RitzPairs& ritz) const {
  const VectorXd& nu = ritz.nu;
  const Index trusted = cols_ - b_, needed = capacity_ - nlocked_;
  Index accepted = 0;
  while (accepted < std::min(trusted, needed) &&
         ritz.coupling.col(accepted).norm() <=
             kResidualTolerance * nu[accepted] + kSolveNoise * nu_max_)
    ++accepted;
  // A locked vector's residual lies mostly along its nearest neighbours in the spectrum, and it
  // caps how small a neighbour's residual can get once the neighbour must stay orthogonal to
  // it: splitting a close pair stalls the one left behind at the tolerance. So the group ends
  // at the widest relative gap among its last quarter.
  if (accepted > 1 && accepted < cols_) {
    Index best = accepted;
    double widest = (nu[accepted - 1] - nu[accepted]) / nu[accepted - 1];
    const Index lowest_end =
        std::max<Index>(1, accepted - (accepted + kGapWindow - 1) / kGapWindow);
    for (Index end = accepted - 1; end >= lowest_end; --end) {
      const double gap = (nu[end - 1] - nu[end]) / nu[end - 1];
      if (gap > widest) widest = gap, best = end;
    }
    accepted = best;
  }
  return accepted;
}

// One product with [V V_next] gives, in place of V's first columns, the group smoothed once
// more, T u = nu u + V_next E y (Krylov relation: no solve), followed by the kept Ritz vectors
// V y (V_next stays: accepted + keep <= m - b). T u has far smaller residuals than u, which
// matters: each locked pair's residual leaks into the later, smaller Ritz values, amplified by
// the ratio of their nu.
void BlockKrylovSchur::restart_vectors(const RitzPairs& ritz, Index accepted, Index keep) {
  MatrixXd coefficients = MatrixXd::Zero(cols_ + b_, accepted + keep);
  coefficients.topLeftCorner(cols_, accepted) =
      ritz.Y.leftCols(accepted) * ritz.nu.head(accepted).asDiagonal();
  coefficients.bottomLeftCorner(b_, accepted) = ritz.coupling.leftCols(accepted);
  coefficients.block(0, accepted, cols_, keep) = ritz.Y.middleCols(accepted, keep);
  multiply_in_place(basis_.leftCols(cols_ + b_), coefficients);
}

// Locks the group basis_.leftCols(accepted). T u is orthogonal to the kept vectors already (so
// are u and V_next); it carries the small components along the locked pairs that the blocks
// without a locked pass left in V, which one pass removes; orthonormalised within the group and
// rotated by a Rayleigh-Ritz step with A, it is locked. The locked pairs' free columns are the
// scratch.
void BlockKrylovSchur::lock(const RitzPairs& ritz, Index accepted) {
  const VectorXd& nu = ritz.nu;
  MatrixXd unused;
  auto group = basis_.leftCols(accepted);
  auto scratch = locked_.middleCols(nlocked_, accepted);
  {
    const AddSeconds timer(split_.orthogonalization_seconds);
    gemm(false, locked_.leftCols(nlocked_), product_tn(locked_.leftCols(nlocked_), group), -1.0,
         1.0, group);
  }
  if (orthonormal_range(group, kLockDrop * nu[accepted - 1] * nu[accepted - 1], unused, scratch) !=
      accepted)
    throw SolverError("spectrum: converged vectors collapsed");
  locked_values_.segment(nlocked_, accepted) = rayleigh_ritz(L_, inv_sqrt_mass_, group, scratch);
  locked_.middleCols(nlocked_, accepted) = group;
  nlocked_ += accepted;
}

// Thick restart: V = the kept Ritz vectors (H = diag(nu)), V_next as it was but orthogonal to
// the new locked T u (it is off by their residual, ~1e-8), so E becomes R E Y.
void BlockKrylovSchur::restart(const RitzPairs& ritz, Index accepted, Index keep) {
  block_ = basis_.middleCols(cols_, b_);
  for (Index j = 0; j < keep; ++j) basis_.col(j) = basis_.col(accepted + j);  // left: no overlap
  cols_ = keep;
  restart_columns_ = keep;
  const MatrixXd R = set_next_block(cols_, b_, coefficients_, 0, true);
  H_.setZero();
  H_.topLeftCorner(keep, keep) = ritz.nu.segment(accepted, keep).asDiagonal();
  H_.block(keep, 0, b_, keep) = R * ritz.coupling.middleCols(accepted, keep);
  H_.block(0, keep, keep, b_) = H_.block(keep, 0, b_, keep).transpose();
}

// Whether the locked pairs hold k and go strictly past the k-th eigenvalue (so a cluster cut
// by k is complete).
bool BlockKrylovSchur::done() const {
  if (nlocked_ <= k_) return false;
  return cluster_end(locked_values_, k_, nlocked_, scale_floor_) < nlocked_;
}

// Hands the pairs locked so far to options.locked_pairs (throttled, see spectrum.h): sorted
// (a group's values may interleave with the previous group's within the tolerance) and
// unscaled, phi = M^(-1/2) psi, into fresh memory: the solver's own buffers are not shared.
void BlockKrylovSchur::publish_locked() {
  const Index count = std::min<Index>(nlocked_, k_);
  if (!options_.locked_pairs || count <= published_) return;
  const double since = seconds_since(last_published_);
  if (since < options_.locked_pairs_interval || since < kPublishCostFactor * publish_seconds_)
    return;
  const auto start = SpectrumClock::now();
  const std::vector<Index> order = ascending_order(locked_values_, nlocked_);
  VectorXd values(count);
  MatrixXd vectors(n_, count);
  for (Index j = 0; j < count; ++j) {
    const Index source = order[static_cast<size_t>(j)];
    values[j] = locked_values_[source];
    vectors.col(j) = inv_sqrt_mass_.cwiseProduct(locked_.col(source));
  }
  options_.locked_pairs(std::move(values), std::move(vectors));
  published_ = count;
  last_published_ = SpectrumClock::now();
  publish_seconds_ = seconds_since(start);
}

// Groups are locked in ascending order, but a group's Rayleigh-Ritz values may interleave with
// the next group's within the tolerance: sorted to be exact, in place, so the basis is never
// held twice. The k pairs and the rest of the k-th's cluster.
ScaledPairs BlockKrylovSchur::sorted_result() {
  permute_in_place(ascending_order(locked_values_, nlocked_), locked_values_.head(nlocked_),
                   locked_.leftCols(nlocked_));
  const Index count = cluster_end(locked_values_, k_, nlocked_, scale_floor_);
  locked_.conservativeResize(Eigen::NoChange, count);
  return {locked_values_.head(count), std::move(locked_)};
}

ScaledPairs BlockKrylovSchur::run() {
  last_published_ = SpectrumClock::now();
  set_next_block(0, 0, coefficients_, 0, true);
  while (!done()) {
    extend();
    const auto ritz_start = SpectrumClock::now();
    const RitzPairs pairs = ritz();
    const Index accepted = choose_group(pairs);
    ++split_.cycles;
    split_.ritz_seconds += seconds_since(ritz_start);
    const Index keep = std::min(shape_.kept, m_ - b_ - accepted);
    {
      const AddSeconds timer(split_.restart_seconds);
      restart_vectors(pairs, accepted, keep);
    }
    if (accepted > 0) {
      // lock() orthogonalises the group against the locked pairs: that part counts as
      // orthogonalisation, so the split's parts add up to the iterations.
      const double orthogonalization_before = split_.orthogonalization_seconds;
      const auto lock_start = SpectrumClock::now();
      lock(pairs, accepted);
      split_.lock_seconds +=
          seconds_since(lock_start) - (split_.orthogonalization_seconds - orthogonalization_before);
      stalled_cycles_ = 0;
    } else if (++stalled_cycles_ > kMaxStalledCycles) {
      throw SolverError("spectrum: block Krylov iteration did not converge");
    }
    if (nlocked_ == capacity_ && !done()) grow_capacity();
    report_progress(options_, static_cast<double>(std::min<Index>(nlocked_, k_)) / k_);
    if (done()) break;
    publish_locked();
    // restart() orthogonalises V_next again: that part counts as orthogonalisation.
    const double orthogonalization_before = split_.orthogonalization_seconds;
    const auto restart_start = SpectrumClock::now();
    restart(pairs, accepted, keep);
    split_.restart_seconds += seconds_since(restart_start) -
                              (split_.orthogonalization_seconds - orthogonalization_before);
  }
  return sorted_result();
}

}  // namespace lapmesh
