#include "lapmesh/report.h"

#include <algorithm>
#include <numeric>
#include <tuple>

#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "operators/laplacian_assembly.h"

namespace lapmesh {
namespace {

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int find(int x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  void unite(int a, int b) { parent_[find(a)] = find(b); }

 private:
  ScratchVector<int> parent_;  // large for the corners of a big mesh: huge pages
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
  const Eigen::MatrixX3i& t = mesh.triangles;

  UnionFind vertex_sets(n);
  int degenerate = 0;
#pragma omp parallel for schedule(static, 8192) reduction(+ : degenerate)
  for (int f = 0; f < m; ++f)
    degenerate += is_degenerate_triangle(mesh.positions.row(t(f, 0)), mesh.positions.row(t(f, 1)),
                                         mesh.positions.row(t(f, 2)));
  r.degenerate_faces = degenerate;
  for (int f = 0; f < m; ++f) {
    vertex_sets.unite(t(f, 0), t(f, 1));
    vertex_sets.unite(t(f, 0), t(f, 2));
  }
  std::vector<char> is_root(n, 0);
  for (int v = 0; v < n; ++v) is_root[vertex_sets.find(v)] = 1;
  r.components = static_cast<int>(std::count(is_root.begin(), is_root.end(), 1));

  // The undirected edges, grouped by their lower end (a counting sort) and within it by the
  // higher end: each face's edge opposite corner k is the slot 3 f + k. One group per edge.
  struct Use {
    int high, slot;
  };
  std::vector<int> start(static_cast<size_t>(n) + 1, 0);
  auto ends = [&](int slot) {
    const int f = slot / 3, k = slot % 3;
    return std::minmax(t(f, (k + 1) % 3), t(f, (k + 2) % 3));
  };
  for (int slot = 0; slot < 3 * m; ++slot) ++start[ends(slot).first + 1];
  for (int v = 0; v < n; ++v) start[v + 1] += start[v];
  ScratchVector<Use> uses(static_cast<size_t>(3) * m);
  {
    std::vector<int> cursor(start.begin(), start.end() - 1);
    for (int slot = 0; slot < 3 * m; ++slot) {
      const auto [low, high] = ends(slot);
      uses[cursor[low]++] = {high, slot};
    }
  }
  // A negative weight is a positive off-diagonal entry L_ij = -w_ij of the cotangent Laplacian:
  // the edge's faces' half cotangents summed as its assembly sums them.
  const Eigen::MatrixX3d half_cot = detail::half_cotangents(mesh.positions, t);
  int negative = 0;
#pragma omp parallel for schedule(static, 4096) reduction(+ : negative)
  for (int v = 0; v < n; ++v) {
    Use* first = uses.data() + start[v];
    Use* last = uses.data() + start[v + 1];
    std::sort(first, last, [](const Use& a, const Use& b) {
      return std::tie(a.high, a.slot) < std::tie(b.high, b.slot);
    });
    for (Use* e = first; e != last;) {
      double weight = 0.0;
      const int high = e->high;
      for (; e != last && e->high == high; ++e) weight += half_cot(e->slot / 3, e->slot % 3);
      if (high != v && -weight > kNegativeWeight) ++negative;
    }
  }
  r.negative_cotan_weights = negative;

  auto corner = [&](int face, int vertex) -> int {
    for (int k = 0; k < 3; ++k)
      if (t(face, k) == vertex) return face * 3 + k;
    return 0;
  };
  UnionFind corner_sets(static_cast<size_t>(m) * 3);
  UnionFind boundary_sets(n);
  std::vector<char> on_boundary(n, 0);
  for (int a = 0; a < n; ++a)
    for (int i = start[a], j; i < start[a + 1]; i = j) {
      const int b = uses[i].high;
      for (j = i; j < start[a + 1] && uses[j].high == b; ++j) {
      }
      if (j - i == 1) {
        boundary_sets.unite(a, b);
        on_boundary[a] = on_boundary[b] = 1;
      } else if (j - i > 2) {
        ++r.non_manifold_edges;
      }
      for (int e = i + 1; e < j; ++e) {
        const int f0 = uses[i].slot / 3, f1 = uses[e].slot / 3;
        corner_sets.unite(corner(f0, a), corner(f1, a));
        corner_sets.unite(corner(f0, b), corner(f1, b));
      }
    }
  std::vector<char> boundary_root(n, 0);
  for (int v = 0; v < n; ++v)
    if (on_boundary[v]) boundary_root[boundary_sets.find(v)] = 1;
  r.boundary_loops = static_cast<int>(std::count(boundary_root.begin(), boundary_root.end(), 1));

  // A vertex is non-manifold when its corners fall into more than one fan.
  std::vector<int> first_fan(n, -1);
  std::vector<char> counted(n, 0);
  for (int f = 0; f < m; ++f)
    for (int k = 0; k < 3; ++k) {
      const int v = t(f, k);
      const int fan = corner_sets.find(f * 3 + k);
      if (first_fan[v] < 0) {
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
