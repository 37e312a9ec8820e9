#pragma once
// The low-frequency eigenbasis ("manifold harmonics") of a mesh Laplacian:
// the k smallest eigenpairs of L phi = lambda M phi with a lumped (diagonal) M.
#include <atomic>
#include <functional>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/mesh.h"
#include "lapmesh/operators.h"

namespace lapmesh {

// How a basis holds Phi: float64, or float32 (half the memory and the bytes a filter streams,
// each entry the double rounded to nearest, so within 2^-24 of it relative; docs/eigenbasis.md
// states what that costs a filter). Eigenvalues and mass stay doubles either way.
enum class BasisPrecision { float64, float32 };

struct Eigenbasis {
  LaplacianKind laplacian = LaplacianKind::cotan;
  MassKind mass_kind = MassKind::voronoi;  // meaningless for the graph Laplacian (M = I)
  Eigen::VectorXd eigenvalues;             // k, ascending
  Eigen::MatrixXd vectors;          // n x k; columns M-orthonormal: Phi^T M Phi = I (or empty)
  Eigen::MatrixXf vectors_float32;  // n x k: Phi held as float32 instead (with_precision), or empty
  Eigen::VectorXd mass;             // n, the diagonal of M (all ones for graph)

  BasisPrecision precision() const {
    return vectors_float32.size() > 0 ? BasisPrecision::float32 : BasisPrecision::float64;
  }
  // Rows and columns of Phi as held, at either precision.
  int vertex_count() const {
    return static_cast<int>(precision() == BasisPrecision::float32 ? vectors_float32.rows()
                                                                   : vectors.rows());
  }
  int vector_count() const {
    return static_cast<int>(precision() == BasisPrecision::float32 ? vectors_float32.cols()
                                                                   : vectors.cols());
  }
  int size() const { return static_cast<int>(eigenvalues.size()); }
  // phi_i as doubles (a float32 entry widened exactly). Input: 0 <= i < vector_count().
  Eigen::VectorXd vector(int i) const;
};

// The basis with Phi held at `precision`: float32 rounds each entry to nearest and frees the
// doubles; float64 widens a float32 basis back (exactly, so its entries stay the rounded ones).
// Inputs: basis (moved from), precision. Output: the basis, eigenvalues and mass unchanged.
Eigenbasis with_precision(Eigenbasis basis, BasisPrecision precision);

// Keeps the first `pairs` eigenpairs (eigenvalues and columns of Phi at its precision).
// Input: 1 <= pairs <= basis.size().
void keep_first_pairs(Eigenbasis& basis, int pairs);

// How the eigenpairs are found (see spectrum.cpp for the method and the crossover).
enum class SpectrumMethod {
  automatic,  // dense up to 1,000 vertices, otherwise block (spectrum.cpp: the crossover)
  dense,      // full dense eigendecomposition: n <= 4000 only (O(n^3))
  lanczos,    // one Spectra shift-invert Lanczos run, with a margin past k
  block,      // block shift-invert Krylov-Schur, converged pairs locked as they come
};

struct SpectrumOptions {
  int k = 100;                           // the default of both front ends (requests::SpectrumSpec)
  std::function<void(double)> progress;  // fraction done in [0, 1]; may be empty
  const std::atomic<bool>* cancel = nullptr;  // checked between Krylov blocks; throws Cancelled
  SpectrumMethod method = SpectrumMethod::automatic;
  // Block method only: columns of the Krylov basis between restarts (0 = chosen from k). Smaller
  // bases cost less per cycle and need more cycles; the result does not depend on it beyond
  // the tolerance.
  int basis_size = 0;
  // Block method only (the others have nothing final before the end): the pairs locked so far,
  // so a caller can use the low frequencies while the rest is computed. Called on the solving
  // thread with at most k pairs, eigenvalues ascending, vectors in the original coordinates and
  // M-orthonormal (as in Eigenbasis), which are the first pairs of the final answer to the
  // solver's tolerance. Called only when more pairs are locked than at the last call, no sooner
  // than `locked_pairs_interval` seconds after it, and no sooner than 10 times as long as the
  // last call took (so copying the pairs and whatever the caller does stays a small fraction of
  // the run). May be empty; an exception it throws ends the computation.
  std::function<void(Eigen::VectorXd eigenvalues, Eigen::MatrixXd vectors)> locked_pairs;
  double locked_pairs_interval = 0.3;
};

// The block method's Krylov basis: b vectors per block (solved together), m basis columns at a
// restart (a multiple of b) and the Ritz vectors kept at a thick restart.
struct KrylovShape {
  Eigen::Index block;
  Eigen::Index basis;
  Eigen::Index kept;
};

// The shape the block method uses for k pairs on n vertices (basis_size > 0 asks for m:
// SpectrumOptions::basis_size). b is 4 for k <= 100 below 100,000 vertices and 8 otherwise, m a
// quarter more than k within [64, 256] (docs/eigenbasis.md says why). The one rule: the solver
// runs with it, and the service sizes a job's memory from it before the job runs.
KrylovShape krylov_shape(int k, int basis_size, Eigen::Index n);

struct SpectrumTimings {
  double assembly_seconds = 0, factorization_seconds = 0, iteration_seconds = 0;
  // Where the block method's iterations go (0 for the other methods; the rest of
  // iteration_seconds is the final checks and the unscaling): the solves with the factor,
  // orthogonalising new blocks, the Rayleigh-Ritz steps on H, locking (the group's
  // orthonormalisation and its Rayleigh-Ritz step with A), and forming the restart vectors.
  double solve_seconds = 0, orthogonalization_seconds = 0, ritz_seconds = 0, lock_seconds = 0,
         restart_seconds = 0;
  // The block method's work in counts, which the machine's load does not change: vectors solved
  // with the factor (Krylov blocks and fresh fill directions) and restart cycles.
  long long vectors_solved = 0;
  int cycles = 0;
};

// Builds L (and M; M = I for graph) of the mesh and returns its k smallest eigenpairs.
// The zero eigenvalues are known: a mesh whose L has C connected components has C of them, with
// the components' indicator functions (M-normalised, components ordered by their lowest vertex)
// as eigenvectors; they come first, exactly 0, and only the rest is solved for (in their
// M-orthogonal complement). When k <= C the answer is the first k of them, with no solve.
// A cluster of equal non-zero eigenvalues (relative gap 1e-6) that k cuts is returned whole:
// the basis may have more than k pairs (size() says how many).
// Every returned pair is converged to 1e-8 relative in the shift-inverted operator (eigenvalues
// to ~1e-14 relative) and checked: ||L phi - lambda M phi||_{M^-1} below 1e-6 of max(lambda,
// the spectrum's scale) (typically 1e-8), Phi^T M Phi = I to 1e-10. The same input gives the
// same bytes (fixed random start, no thread-count-dependent sums).
// Throws ParameterError when k < 1 or k is too large for n vertices (k > n/2 on meshes too big
// for the dense solve), InputError when a vertex has no area, Cancelled when *cancel is set.
Eigenbasis compute_eigenbasis(const Mesh& mesh, LaplacianKind laplacian, MassKind mass,
                              const SpectrumOptions& options, SpectrumTimings* timings = nullptr);

// The same on operators already built (laplace_operators of this kind and mass), so that a
// caller that also keeps them builds them once. The basis is labelled with the kinds (the mass
// kind as mass_kind_used names it).
Eigenbasis compute_eigenbasis(const LaplaceOperators& operators, LaplacianKind laplacian,
                              MassKind mass, const SpectrumOptions& options,
                              SpectrumTimings* timings = nullptr);

// The largest k that compute_eigenbasis accepts for a mesh of n vertices with the automatic
// method: n for the meshes it solves densely, n / 2 above.
int max_eigenpairs(int vertices);

// The same on given operators: L (n x n, symmetric positive semi-definite) and the diagonal of M
// (n positive entries). Returns eigenvalues, vectors and mass; the kinds are left at defaults.
Eigenbasis compute_eigenbasis(const Eigen::SparseMatrix<double>& L, const Eigen::VectorXd& mass,
                              const SpectrumOptions& options, SpectrumTimings* timings = nullptr);

}  // namespace lapmesh
