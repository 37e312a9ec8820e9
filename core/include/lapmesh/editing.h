#pragma once
// Laplacian surface editing (Sorkine et al. 2004) with hard constraints, and the pieces shared
// with ARAP editing (arap.h): the edit region, ROI selection, the seed's "stretch" preset.
//
// Vertex roles. The ROI is the set of vertices that may move. Inside it, anchors stay at their
// rest positions and handles go to targets given per solve; the remaining ROI vertices are the
// free vertices (the unknowns). Every vertex outside the ROI stays at its rest position.
//
// Energy, exactly as implemented. With x0 the rest positions, L the chosen Laplacian
// (laplacian.h, positive semi-definite convention) and M the lumped mass (mass.h, Voronoi for the
// cotangent Laplacian, M = I for the graph Laplacian), LaplacianEditor returns the minimiser of
//   E(x) = sum over i in ROI (handles and anchors included) of |(L x)_i - (L x0)_i|^2 / M_ii
// over the free vertices, with x_v = x0_v for every anchor and every vertex outside the ROI and
// x_h = target_h for every handle. (The discrete integral of |Delta x - Delta x0|^2 dA, since
// Delta = M^-1 L.) The minimiser is unique: some constrained vertex must be connected to every
// free vertex, which the constructor checks.
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "lapmesh/laplacian.h"
#include "lapmesh/mesh.h"
#include "lapmesh/operators.h"

namespace lapmesh {

// Which vertices may move and which are held. Ids are vertex ids of the mesh.
struct EditRegion {
  std::vector<int> roi;      // may move; duplicates are ignored; must contain every handle
  std::vector<int> anchors;  // held at rest; anchors outside the ROI are held anyway (allowed)
  std::vector<int> handles;  // moved to the targets given to solve(), in this order; no repeats
};

// Vertices whose distance from `center` along mesh edges (Dijkstra over edge lengths, an
// upper bound of the geodesic distance) is at most `radius`; sorted ids, center included.
// Throws ParameterError for an unknown center or a negative or non-finite radius.
std::vector<int> vertices_within_distance(const Mesh& mesh, int center, double radius);

// The seed's preset: ROI = every vertex, anchor = the vertex lowest along `axis` (0, 1, 2 for
// x, y, z), handle = the highest, moved by rate * (extent of the mesh along the axis) along it.
struct StretchSetup {
  EditRegion region;
  Eigen::MatrixX3d handle_targets;  // 1 x 3
};
StretchSetup stretch_setup(const Mesh& mesh, int axis, double rate);

// A linear editing session: everything that depends only on the mesh, the Laplacian and the
// vertex roles (the operator, the normal equations and their sparse Cholesky factorisation) is
// built once by the constructor; solve() then costs a sparse product and one back-substitution.
// The constructor throws ParameterError for an unknown vertex id, an empty ROI, no handle, a
// handle outside the ROI, a handle repeated or also an anchor, a connected part of the ROI
// with no constrained vertex (it could float), or a singular system (an ROI vertex with zero
// area, e.g. surrounded by degenerate triangles: use the robust Laplacian). Rows are weighted
// by 1 / area (voronoi for cotan, the intrinsic areas for robust; none for graph).
class LaplacianEditor {
 public:
  LaplacianEditor(const Mesh& mesh, LaplacianKind kind, const EditRegion& region);
  // The same on the mesh's operators built beforehand (laplace_operators(kind, MassKind::voronoi,
  // mesh.positions, mesh.triangles)), for a front end that keeps them per mesh: a session then
  // costs what its ROI reads of them, not a new operator. Throws ParameterError for operators
  // of another size.
  LaplacianEditor(const Mesh& mesh, const LaplaceOperators& operators, LaplacianKind kind,
                  const EditRegion& region);
  ~LaplacianEditor();
  LaplacianEditor(LaplacianEditor&&) noexcept;
  LaplacianEditor& operator=(LaplacianEditor&&) noexcept;

  // Input: one target position per handle (rows in the order of region.handles).
  // Output: all n vertex positions, in the mesh's vertex order.
  // Throws ParameterError for a wrong row count or a non-finite target. Thread-safe: concurrent
  // calls are serialised internally (the factorisation's workspace is shared).
  Eigen::MatrixX3d solve(const Eigen::MatrixX3d& handle_targets) const;

  const std::vector<int>& handles() const;
  int free_vertex_count() const;
  // Bytes the session holds (its copy of the rest positions, the vertex index, the
  // factorisation), for a cache's budget.
  std::size_t memory_bytes() const;

 private:
  LaplacianEditor(const Mesh& mesh, const LaplaceOperators* operators, LaplacianKind kind,
                  const EditRegion& region);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lapmesh
