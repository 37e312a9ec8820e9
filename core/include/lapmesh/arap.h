#pragma once
// As-rigid-as-possible surface editing (Sorkine & Alexa 2007), with the vertex roles of
// editing.h (ROI, anchors, handles; everything outside the ROI held at rest).
//
// Energy. With rest positions p, deformed positions x, one rotation R_i per vertex (its cell:
// the vertex and its one-ring) and edge weights w_ij,
//   E(x) = sum over all vertices i, sum over neighbours j of i, of
//          w_ij |(x_i - x_j) - R_i (p_i - p_j)|^2,   each R_i the best rotation for x.
// Only cells touching the ROI can be deformed, so the sum is evaluated over those.
// Weights: w_ij = max(c_ij, 1e-4 * mean |c|) where c_ij = (cot a_ij + cot b_ij) / 2 is the
// cotangent weight (laplacian.h; one term on a boundary edge). Obtuse triangles make c_ij
// negative, which would let a term reward stretching; the floor keeps every term a penalty
// (E >= 0, E = 0 exactly for rigid motions) and the global matrix positive definite even on
// edges whose triangles are all degenerate.
// Iteration (one "iteration" = one global and one local step):
//   global: x_free from L_w x = b(R) with the anchors, the handles and the outside held, where
//          L_w is the weighted Laplacian restricted to the free vertices, factorised once;
//   local: R_i = the rotation maximising trace(R_i S_i) for the cell's covariance S_i, the
//          rotation of the SVD with the smallest singular pair's sign flipped when it would be a
//          reflection; computed by Horn's quaternion method (the leading eigenvector of a 4x4
//          symmetric matrix, as in QCP), by the SVD for a nearly collinear cell.
// The iteration is Anderson-accelerated (arap.cpp); an accelerated iterate is only kept when it
// lowers E. Both steps minimise E exactly over their variables, so E never increases. The rotations
// are the warm start: a solve begins with a global step using the rotations it is given (identity
// from the rest state, so such a solve begins with the cotangent-weighted harmonic
// interpolation of the handle displacements), and a drag passes each frame the state the last
// one left (ArapWarmStart).
#include <atomic>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "lapmesh/editing.h"
#include "lapmesh/mesh.h"

namespace lapmesh {

struct ArapOptions {
  // >= 1. The default lets a one-shot edit converge (it usually stops on the tolerance well
  // before); a drag's frames, warm-started, can take a few each.
  int max_iterations = 100;
  // Stop once a local-global step would move no vertex more than tolerance * (bounding-box
  // diagonal): the fixed-point residual, checked before each step is taken. It is smaller than
  // the distance from the solution by the iteration's slow contraction, hence the small default.
  double tolerance = 1e-5;
  // Anderson acceleration of the local-global iteration: how many past steps it combines
  // (0 = plain local-global steps).
  int anderson_history = 5;
  // Threads for the solve's loops and back-substitutions (0 = OpenMP's default). The answer is
  // the same for any count. One by default: on a quiet machine more threads shorten a drag
  // frame, but when other work holds the cores a team waits at every barrier for a preempted
  // thread and a frame takes far longer (docs/editing.md, "Threads", has the figures).
  int threads = 1;
  // When given, checked before every iteration: once set, the solve throws Cancelled.
  const std::atomic<bool>* cancel = nullptr;
};

struct ArapResult {
  Eigen::MatrixX3d positions;    // n x 3, the mesh's vertex order
  std::vector<double> energies;  // energies[k]: E after iteration k; back() is E of positions
  int iterations = 0;            // iterations run
  bool converged = false;        // stopped by the tolerance rather than max_iterations
};

// Where a solve starts and what it leaves for the next frame of a drag: the rotation of every
// active cell and the free vertices' positions. Default-constructed (empty) = the rest state.
struct ArapWarmStart {
  std::vector<Eigen::Matrix3d> rotations;
  Eigen::MatrixX3d free_positions;
  bool empty() const { return rotations.empty(); }
};

// What every ARAP session of one mesh reads: the floored cotangent weights above (w_ij off the
// diagonal, as an n x n matrix of the Laplacian's pattern) and the bounding-box diagonal (the
// tolerance's scale). Built once per mesh by a front end that keeps them.
struct ArapWeights {
  Eigen::SparseMatrix<double> weights;
  double scale = 1;
};
ArapWeights arap_weights(const Mesh& mesh);

// An ARAP editing session. The constructor validates the region exactly as LaplacianEditor does
// (same ParameterErrors) and factorises the global matrix once; each solve() runs iterations
// from a warm start, so a drag keeps converging over successive frames.
class ArapEditor {
 public:
  ArapEditor(const Mesh& mesh, const EditRegion& region);
  // The same on the mesh's arap_weights built beforehand: a session then costs what its ROI and
  // its one-ring read of them. Throws ParameterError for weights of another size.
  ArapEditor(const Mesh& mesh, const ArapWeights& weights, const EditRegion& region);
  ~ArapEditor();
  ArapEditor(ArapEditor&&) noexcept;
  ArapEditor& operator=(ArapEditor&&) noexcept;

  // Input: one target per handle (rows in the order of region.handles), iteration options, and
  // the warm start: null or empty for the rest state (the answer then depends on the targets and
  // options alone); when given, the solve starts from it and leaves its own final state there.
  // Throws ParameterError for a wrong row count, a non-finite target, max_iterations < 1, a
  // negative tolerance or a warm start of another session's size. Thread-safe (the factor's
  // solves are serialised inside it); concurrent calls must not share one warm start.
  ArapResult solve(const Eigen::MatrixX3d& handle_targets, const ArapOptions& options,
                   ArapWarmStart* warm) const;
  // The same with the session's own warm start: each call continues from the previous call's
  // state (one drag per session; concurrent calls are serialised).
  ArapResult solve(const Eigen::MatrixX3d& handle_targets, const ArapOptions& options = {});

  const std::vector<int>& handles() const;
  int free_vertex_count() const;
  // Bytes the session holds (rest positions, the cells' arrays, the factorisation, its own warm
  // start), for a cache's budget.
  std::size_t memory_bytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lapmesh
