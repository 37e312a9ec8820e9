#include "lapmesh/report.h"

#include <algorithm>
#include <numeric>
#include <tuple>

#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"

namespace lapmesh {
namespace {

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  size_t find(size_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  void unite(size_t a, size_t b) { parent_[find(a)] = find(b); }

 private:
  std::vector<size_t> parent_;
};

// A weight counts as negative below this (weights are dimensionless; rounding of a right angle's
// zero cotangent stays far above it).
constexpr double kNegativeWeight = 1e-12;

std::string plural(int count, const std::string& one, const std::string& many) {
  return std::to_string(count) + " " + (count == 1 ? one : many);
}

}  // namespace

MeshReport mesh_report(const Mesh& mesh, const CleaningStats& cleaning) {
  MeshReport r;
  const int n = mesh.vertex_count(), m = mesh.face_count();
  r.vertices = n;
  r.faces = m;
  r.welded_vertices = cleaning.welded_vertices;
  r.removed_unreferenced_vertices = cleaning.removed_unreferenced_vertices;
  r.removed_repeated_index_faces = cleaning.removed_repeated_index_faces;
  if (n > 0) {
    r.bbox_min = mesh.positions.colwise().minCoeff().transpose();
    r.bbox_max = mesh.positions.colwise().maxCoeff().transpose();
  }
  r.area = surface_area(mesh.positions, mesh.triangles);

  UnionFind vertex_sets(n);
  for (int f = 0; f < m; ++f) {
    vertex_sets.unite(mesh.triangles(f, 0), mesh.triangles(f, 1));
    vertex_sets.unite(mesh.triangles(f, 0), mesh.triangles(f, 2));
    if (is_degenerate_triangle(mesh.positions.row(mesh.triangles(f, 0)),
                               mesh.positions.row(mesh.triangles(f, 1)),
                               mesh.positions.row(mesh.triangles(f, 2))))
      ++r.degenerate_faces;
  }
  // L_ij = -w_ij: a negative weight is a positive off-diagonal entry (each edge counted once).
  const Eigen::SparseMatrix<double> L = cotan_laplacian(mesh.positions, mesh.triangles);
  for (int c = 0; c < L.outerSize(); ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, c); it; ++it)
      if (it.row() < it.col() && it.value() > kNegativeWeight) ++r.negative_cotan_weights;

  std::vector<char> is_root(n, 0);
  for (int v = 0; v < n; ++v) is_root[vertex_sets.find(v)] = 1;
  r.components = static_cast<int>(std::count(is_root.begin(), is_root.end(), 1));

  // Undirected edges with the face and corner slots that use them; sorted so equal edges meet.
  std::vector<std::tuple<int, int, int>> edges;  // (low, high, face)
  edges.reserve(static_cast<size_t>(m) * 3);
  for (int f = 0; f < m; ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.triangles(f, k), b = mesh.triangles(f, (k + 1) % 3);
      edges.emplace_back(std::min(a, b), std::max(a, b), f);
    }
  std::sort(edges.begin(), edges.end());

  auto corner = [&](int face, int vertex) -> size_t {
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(face, k) == vertex) return static_cast<size_t>(face) * 3 + k;
    return 0;
  };
  UnionFind corner_sets(static_cast<size_t>(m) * 3);
  UnionFind boundary_sets(n);
  std::vector<char> on_boundary(n, 0);
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && std::get<0>(edges[j]) == std::get<0>(edges[i]) &&
           std::get<1>(edges[j]) == std::get<1>(edges[i]))
      ++j;
    const int a = std::get<0>(edges[i]), b = std::get<1>(edges[i]);
    const size_t uses = j - i;
    if (uses == 1) {
      boundary_sets.unite(a, b);
      on_boundary[a] = on_boundary[b] = 1;
    } else if (uses > 2) {
      ++r.non_manifold_edges;
    }
    for (size_t e = i + 1; e < j; ++e) {
      const int f0 = std::get<2>(edges[i]), f1 = std::get<2>(edges[e]);
      corner_sets.unite(corner(f0, a), corner(f1, a));
      corner_sets.unite(corner(f0, b), corner(f1, b));
    }
    i = j;
  }
  std::vector<char> boundary_root(n, 0);
  for (int v = 0; v < n; ++v)
    if (on_boundary[v]) boundary_root[boundary_sets.find(v)] = 1;
  r.boundary_loops = static_cast<int>(std::count(boundary_root.begin(), boundary_root.end(), 1));

  // A vertex is non-manifold when its corners fall into more than one fan.
  std::vector<size_t> first_fan(n, SIZE_MAX);
  std::vector<char> counted(n, 0);
  for (int f = 0; f < m; ++f)
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.triangles(f, k);
      const size_t fan = corner_sets.find(static_cast<size_t>(f) * 3 + k);
      if (first_fan[v] == SIZE_MAX) {
        first_fan[v] = fan;
      } else if (first_fan[v] != fan && !counted[v]) {
        counted[v] = 1;
        ++r.non_manifold_vertices;
      }
    }

  if (r.removed_unreferenced_vertices > 0)
    r.warnings.push_back("removed " +
                         plural(r.removed_unreferenced_vertices, "vertex", "vertices") +
                         " that no face uses; vertex ids are those of the cleaned mesh");
  if (r.removed_repeated_index_faces > 0)
    r.warnings.push_back("removed " + plural(r.removed_repeated_index_faces, "face", "faces") +
                         " with a repeated vertex index");
  if (r.components > 1)
    r.warnings.push_back(plural(r.components, "connected component", "connected components") +
                         ": the spectrum starts with as many zero eigenvalues");
  if (r.non_manifold_edges > 0 || r.non_manifold_vertices > 0)
    r.warnings.push_back("non-manifold mesh (" + plural(r.non_manifold_edges, "edge", "edges") +
                         ", " + plural(r.non_manifold_vertices, "vertex", "vertices") +
                         "): the cotangent Laplacian is still defined but less meaningful");
  if (r.negative_cotan_weights > 0)
    r.warnings.push_back(plural(r.negative_cotan_weights, "edge has", "edges have") +
                         " a negative cotangent weight (obtuse angles): the robust Laplacian "
                         "(laplacian \"robust\") has none");
  if (r.degenerate_faces > 0)
    r.warnings.push_back(plural(r.degenerate_faces, "zero-area face", "zero-area faces") +
                         " contribute nothing to the Laplacian and mass");
  return r;
}

}  // namespace lapmesh
