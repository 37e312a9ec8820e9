#include "lapmesh/editing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <queue>
#include <string>

#include "editing/editing_internal.h"
#include "lapmesh/error.h"
#include "lapmesh/mass.h"
#include "lapmesh/operators.h"

namespace lapmesh {
namespace detail {
namespace {

void check_vertex_id(int v, int vertex_count, const char* role) {
  if (v < 0 || v >= vertex_count)
    throw ParameterError(std::string(role) + " vertex " + std::to_string(v) +
                         " does not exist (the mesh has " + std::to_string(vertex_count) +
                         " vertices)");
}

}  // namespace

VertexRoles vertex_roles(const Mesh& mesh, const EditRegion& region) {
  const int n = mesh.vertex_count();
  VertexRoles roles;
  roles.roi_index.assign(n, -1);
  roles.free_index.assign(n, -1);
  roles.handle_index.assign(n, -1);
  for (int v : region.roi) check_vertex_id(v, n, "ROI");
  for (int v : region.anchors) check_vertex_id(v, n, "anchor");
  for (int v : region.handles) check_vertex_id(v, n, "handle");
  if (region.roi.empty()) throw ParameterError("the ROI is empty");
  if (region.handles.empty()) throw ParameterError("at least one handle is needed");

  roles.roi = region.roi;
  std::sort(roles.roi.begin(), roles.roi.end());
  roles.roi.erase(std::unique(roles.roi.begin(), roles.roi.end()), roles.roi.end());
  for (size_t i = 0; i < roles.roi.size(); ++i) roles.roi_index[roles.roi[i]] = static_cast<int>(i);

  std::vector<char> anchored(n, 0);
  for (int v : region.anchors) anchored[v] = 1;
  roles.handles = region.handles;
  for (size_t i = 0; i < roles.handles.size(); ++i) {
    const int h = roles.handles[i];
    if (roles.handle_index[h] >= 0)
      throw ParameterError("handle vertex " + std::to_string(h) + " is given twice");
    if (roles.roi_index[h] < 0)
      throw ParameterError("handle vertex " + std::to_string(h) + " is outside the ROI");
    if (anchored[h])
      throw ParameterError("vertex " + std::to_string(h) + " is both a handle and an anchor");
    roles.handle_index[h] = static_cast<int>(i);
  }
  for (int v : roles.roi)
    if (!anchored[v] && roles.handle_index[v] < 0) {
      roles.free_index[v] = static_cast<int>(roles.free.size());
      roles.free.push_back(v);
    }
  return roles;
}

// A part is free exactly when a search from one of its free vertices along the free vertices
// meets no other vertex: then it is closed under adjacency, a whole connected part of the mesh.
// The free vertices are started from in ascending order, so the vertex named is the smallest of
// its part.
void check_every_part_is_held(const Eigen::SparseMatrix<double>& adjacency,
                              const VertexRoles& roles) {
  std::vector<char> seen(roles.free.size(), 0);
  std::vector<int> stack;
  for (size_t start = 0; start < roles.free.size(); ++start) {
    if (seen[start]) continue;
    seen[start] = 1;
    stack.assign(1, roles.free[start]);
    bool held = false;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      for (Eigen::SparseMatrix<double>::InnerIterator it(adjacency, v); it; ++it) {
        const int w = static_cast<int>(it.row());
        const int f = roles.free_index[w];
        if (f < 0) {
          held = true;
        } else if (!seen[f]) {
          seen[f] = 1;
          stack.push_back(w);
        }
      }
    }
    if (!held)
      throw ParameterError("the connected part of the mesh containing vertex " +
                           std::to_string(roles.free[start]) +
                           " lies entirely in the ROI with no anchor or handle, so its position is "
                           "undetermined: add an anchor or a handle there, or shrink the ROI");
  }
}

void check_handle_targets(const Eigen::MatrixX3d& targets, size_t handle_count) {
  if (static_cast<size_t>(targets.rows()) != handle_count)
    throw ParameterError("expected " + std::to_string(handle_count) + " handle target(s), got " +
                         std::to_string(targets.rows()));
  for (Eigen::Index i = 0; i < targets.rows(); ++i)
    if (!targets.row(i).allFinite())
      throw ParameterError("handle target " + std::to_string(i) + " is not a finite position");
}

std::unique_ptr<SparseCholesky> factorise_system(const Eigen::SparseMatrix<double>& matrix,
                                                 const char* what, CholeskySolves solves) {
  try {
    return std::make_unique<SparseCholesky>(matrix, solves);
  } catch (const NotPositiveDefinite&) {
    throw ParameterError(std::string("the ") + what +
                         " is singular or not positive definite (degenerate triangles in or "
                         "around the ROI?)");
  }
}

}  // namespace detail

std::vector<int> vertices_within_distance(const Mesh& mesh, int center, double radius) {
  const int n = mesh.vertex_count();
  detail::check_vertex_id(center, n, "ROI center");
  if (!std::isfinite(radius) || radius < 0)
    throw ParameterError("the ROI radius must be a finite number >= 0, got " +
                         std::to_string(radius));
  // Neighbours in one flat array (CSR, per vertex in face order): a vector per vertex cost more
  // allocations than a drag frame's whole solve.
  std::vector<int> first(static_cast<std::size_t>(n) + 1, 0);
  for (int f = 0; f < mesh.face_count(); ++f)
    for (int k = 0; k < 3; ++k) {
      ++first[mesh.triangles(f, k) + 1];
      ++first[mesh.triangles(f, (k + 1) % 3) + 1];
    }
  for (int v = 0; v < n; ++v) first[v + 1] += first[v];
  std::vector<int> fill(first.begin(), first.end() - 1);
  std::vector<int> neighbours(static_cast<std::size_t>(first[n]));
  for (int f = 0; f < mesh.face_count(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.triangles(f, k), b = mesh.triangles(f, (k + 1) % 3);
      neighbours[fill[a]++] = b;
      neighbours[fill[b]++] = a;
    }
  std::vector<double> distance(n, std::numeric_limits<double>::infinity());
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
  distance[center] = 0;
  queue.emplace(0.0, center);
  std::vector<int> within;
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > distance[v]) continue;  // a stale entry
    within.push_back(v);
    for (int j = first[v]; j < first[v + 1]; ++j) {
      const int w = neighbours[j];
      const double through_v = d + (mesh.positions.row(v) - mesh.positions.row(w)).norm();
      if (through_v <= radius && through_v < distance[w]) {
        distance[w] = through_v;
        queue.emplace(through_v, w);
      }
    }
  }
  std::sort(within.begin(), within.end());
  return within;
}

StretchSetup stretch_setup(const Mesh& mesh, int axis, double rate) {
  if (axis < 0 || axis > 2) throw ParameterError("the stretch axis must be x, y or z");
  if (!std::isfinite(rate)) throw ParameterError("the stretch rate must be a finite number");
  if (mesh.vertex_count() == 0) throw ParameterError("the mesh has no vertices");
  Eigen::Index lowest, highest;
  const double low = mesh.positions.col(axis).minCoeff(&lowest);
  const double high = mesh.positions.col(axis).maxCoeff(&highest);
  if (!(high > low)) throw ParameterError("the mesh is flat along the stretch axis");
  StretchSetup setup;
  setup.region.roi.resize(mesh.vertex_count());
  std::iota(setup.region.roi.begin(), setup.region.roi.end(), 0);
  setup.region.anchors = {static_cast<int>(lowest)};
  setup.region.handles = {static_cast<int>(highest)};
  setup.handle_targets = mesh.positions.row(highest);
  setup.handle_targets(0, axis) += rate * (high - low);
  return setup;
}

// Unknowns are the free vertices' displacements d = x - x0, so that the right-hand side is
// exactly zero when no handle moves and round-off scales with the edit, not with the
// coordinates. With R = ROI rows, F = free and H = handle columns of L, W = M^-1 on R:
//   (L_RF^T W L_RF) d_F = -(L_RF^T W L_RH) d_H.
// L_FF is positive definite when every free vertex is connected to a constrained one (checked),
// and L_RF contains it, so the normal matrix is positive definite. Its condition number is the
// square of L's; displacement unknowns keep that harmless for interactive edits.
struct LaplacianEditor::Impl {
  Eigen::MatrixX3d rest;
  detail::VertexRoles roles;
  Eigen::SparseMatrix<double> handle_coupling;  // L_RF^T W L_RH, |F| x |H|
  std::unique_ptr<SparseCholesky> factor;
};

LaplacianEditor::LaplacianEditor(const Mesh& mesh, LaplacianKind kind, const EditRegion& region)
    : LaplacianEditor(mesh, nullptr, kind, region) {}

LaplacianEditor::LaplacianEditor(const Mesh& mesh, const LaplaceOperators& operators,
                                 LaplacianKind kind, const EditRegion& region)
    : LaplacianEditor(mesh, &operators, kind, region) {}

LaplacianEditor::LaplacianEditor(const Mesh& mesh, const LaplaceOperators* operators,
                                 LaplacianKind kind, const EditRegion& region)
    : impl_(std::make_unique<Impl>()) {
  impl_->rest = mesh.positions;
  impl_->roles = detail::vertex_roles(mesh, region);
  const detail::VertexRoles& roles = impl_->roles;
  if (roles.free.empty()) return;

  // The robust Laplacian's L and areas come from one intrinsic triangulation, built once (here,
  // or by the caller for every session of the mesh).
  std::optional<LaplaceOperators> built;
  if (!operators)
    operators =
        &built.emplace(laplace_operators(kind, MassKind::voronoi, mesh.positions, mesh.triangles));
  const LaplaceOperators& ops = *operators;
  if (ops.laplacian.rows() != mesh.vertex_count() || ops.mass.size() != mesh.vertex_count())
    throw ParameterError("the Laplacian given to the editor is of another mesh");
  detail::check_every_part_is_held(ops.laplacian, roles);
  const Eigen::SparseMatrix<double>& L = ops.laplacian;
  Eigen::VectorXd row_weight = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(roles.roi.size()));
  if (kind != LaplacianKind::graph) {
    const Eigen::VectorXd& area = ops.mass;
    for (size_t i = 0; i < roles.roi.size(); ++i) {
      if (!(area[roles.roi[i]] > 0))
        throw ParameterError("ROI vertex " + std::to_string(roles.roi[i]) +
                             " has zero area (only degenerate triangles around it): the cotangent "
                             "editing energy is undefined there; use the robust Laplacian "
                             "(laplacian \"robust\"), which gives every vertex an area");
      row_weight[static_cast<Eigen::Index>(i)] = 1.0 / area[roles.roi[i]];
    }
  }

  // L is symmetric, so column v holds row v: L_RF and L_RH come from the columns of F and H.
  auto roi_rows_of_columns = [&](const std::vector<int>& columns) {
    std::vector<Eigen::Triplet<double>> entries;
    for (size_t c = 0; c < columns.size(); ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(L, columns[c]); it; ++it)
        if (roles.roi_index[it.row()] >= 0)
          entries.emplace_back(roles.roi_index[it.row()], static_cast<int>(c), it.value());
    Eigen::SparseMatrix<double> block(static_cast<Eigen::Index>(roles.roi.size()),
                                      static_cast<Eigen::Index>(columns.size()));
    block.setFromTriplets(entries.begin(), entries.end());
    return block;
  };
  const Eigen::SparseMatrix<double> L_RF = roi_rows_of_columns(roles.free);
  const Eigen::SparseMatrix<double> weighted_L_RF = row_weight.asDiagonal() * L_RF;
  const Eigen::SparseMatrix<double> normal = L_RF.transpose() * weighted_L_RF;
  impl_->handle_coupling = weighted_L_RF.transpose() * roi_rows_of_columns(roles.handles);
  impl_->factor =
      detail::factorise_system(normal, "Laplacian editing system", CholeskySolves::supernodal);
}

LaplacianEditor::~LaplacianEditor() = default;
LaplacianEditor::LaplacianEditor(LaplacianEditor&&) noexcept = default;
LaplacianEditor& LaplacianEditor::operator=(LaplacianEditor&&) noexcept = default;

Eigen::MatrixX3d LaplacianEditor::solve(const Eigen::MatrixX3d& handle_targets) const {
  const detail::VertexRoles& roles = impl_->roles;
  detail::check_handle_targets(handle_targets, roles.handles.size());
  Eigen::MatrixX3d positions = impl_->rest;
  Eigen::MatrixX3d handle_displacement(handle_targets.rows(), 3);
  for (size_t i = 0; i < roles.handles.size(); ++i) {
    const Eigen::Index row = static_cast<Eigen::Index>(i);
    handle_displacement.row(row) = handle_targets.row(row) - impl_->rest.row(roles.handles[i]);
    positions.row(roles.handles[i]) = handle_targets.row(row);
  }
  if (roles.free.empty()) return positions;
  const Eigen::MatrixXd free_displacement =
      impl_->factor->solve(-(impl_->handle_coupling * handle_displacement));
  for (size_t i = 0; i < roles.free.size(); ++i)
    positions.row(roles.free[i]) += free_displacement.row(static_cast<Eigen::Index>(i));
  return positions;
}

const std::vector<int>& LaplacianEditor::handles() const { return impl_->roles.handles; }

namespace detail {
std::size_t bytes_of(const Eigen::SparseMatrix<double>& matrix) {
  return static_cast<std::size_t>(matrix.nonZeros()) * (sizeof(double) + sizeof(int)) +
         static_cast<std::size_t>(matrix.outerSize() + 1) * sizeof(int);
}
std::size_t bytes_of(const VertexRoles& roles) {
  return bytes_of(roles.roi) + bytes_of(roles.free) + bytes_of(roles.handles) +
         bytes_of(roles.roi_index) + bytes_of(roles.free_index) + bytes_of(roles.handle_index);
}
}  // namespace detail

std::size_t LaplacianEditor::memory_bytes() const {
  return sizeof(Impl) + sizeof(double) * static_cast<std::size_t>(impl_->rest.size()) +
         detail::bytes_of(impl_->roles) + detail::bytes_of(impl_->handle_coupling) +
         (impl_->factor ? impl_->factor->memory_bytes() : 0);
}

int LaplacianEditor::free_vertex_count() const {
  return static_cast<int>(impl_->roles.free.size());
}

}  // namespace lapmesh
