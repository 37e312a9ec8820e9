#include "lapmesh/report.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <numeric>
#include <vector>

#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "operators/laplacian_assembly.h"
#include "platform/memory.h"

namespace lapmesh {
namespace {

// A union-find that threads share: a root is linked under a lower root by compare-and-swap, so
// a link lost to another thread is retried from the new roots, and finds halve paths with plain
// atomic stores (any parent a thread sees is an ancestor, so a stale one only costs a step).
// Which root a set ends with depends on the threads' timing; how many sets there are does not.
class SharedUnionFind {
 public:
  explicit SharedUnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int find(int x) {
    for (;;) {
      const int p = at(x).load(std::memory_order_relaxed);
      if (p == x) return x;
      const int g = at(p).load(std::memory_order_relaxed);
      if (g != p) at(x).store(g, std::memory_order_relaxed);
      x = g;
    }
  }
  void unite(int a, int b) {
    for (;;) {
      a = find(a);
      b = find(b);
      if (a == b) return;
      if (a < b) std::swap(a, b);
      int expected = a;  // a must still be a root
      if (at(a).compare_exchange_weak(expected, b, std::memory_order_relaxed)) return;
    }
  }
  // The number of sets among the elements `member` accepts; after every unite has returned.
  template <class Member>
  int count_roots(Member member) {
    int roots = 0;
    const int n = static_cast<int>(parent_.size());
#pragma omp parallel for schedule(static, 16384) reduction(+ : roots)
    for (int v = 0; v < n; ++v) roots += member(v) && parent_[v] == v;
    return roots;
  }

 private:
  std::atomic_ref<int> at(int x) { return std::atomic_ref<int>(parent_[x]); }
  ScratchVector<int> parent_;  // large for a big mesh: huge pages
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
  const Eigen::MatrixX3i& t = mesh.triangles;

  // One pass over the faces for what the report needs of their geometry: degenerate or not, the
  // area (summed in face order, as surface_area sums it), the half cotangents (as the cotangent
  // Laplacian's assembly has them) and which corner, if any, has a negative one (an obtuse
  // angle: a face has at most one). Positions are read through a row-major copy, one cache line
  // per corner rather than three, fetched a few faces ahead since faces name vertices all over
  // the mesh.
  ScratchVector<double> xyz(static_cast<size_t>(3) * n);
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>> points(xyz.data(), n, 3);
  points = mesh.positions;
  ScratchVector<double> face_area(static_cast<size_t>(m));
  ScratchVector<double> half_cot(static_cast<size_t>(3) * m);  // 3 f + k: the corner k of f
  ScratchVector<std::uint8_t> obtuse(static_cast<size_t>(m));  // that corner, or 3
  constexpr int kAhead = 16;
  int degenerate = 0;
#pragma omp parallel for schedule(static, 8192) reduction(+ : degenerate)
  for (int f = 0; f < m; ++f) {
    if (f + kAhead < m)
      for (int k = 0; k < 3; ++k) __builtin_prefetch(points.row(t(f + kAhead, k)).data());
    const Eigen::Vector3d p[3] = {points.row(t(f, 0)), points.row(t(f, 1)), points.row(t(f, 2))};
    double* face = half_cot.data() + 3 * static_cast<size_t>(f);
    obtuse[f] = 3;
    if (is_degenerate_triangle(p[0], p[1], p[2])) {
      ++degenerate;
      face_area[f] = face[0] = face[1] = face[2] = 0.0;
      continue;
    }
    const double doubled_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    face_area[f] = 0.5 * doubled_area;
    detail::face_half_cotangents(p, doubled_area, face);
    for (int k = 0; k < 3; ++k)
      if (face[k] < 0) obtuse[f] = static_cast<std::uint8_t>(k);
  }
  r.degenerate_faces = degenerate;
  for (const double area : face_area) r.area += area;

  // Each vertex's corners in face order, by a counting sort: the corner (3 f + k for t(f, k) = v)
  // and the corner's two other vertices t(f, k + 1), t(f, k + 2), written here while the faces
  // are read in order so that the per-vertex work below reads its lists in order. All that
  // follows is local to one vertex and its corners, so it runs over the vertices in parallel; an
  // edge is seen from both ends and counted at its lower one.
  ScratchVector<int> start;
  start.assign(static_cast<size_t>(n) + 1, 0);
  for (int k = 0; k < 3; ++k)
    for (int f = 0; f < m; ++f) ++start[t(f, k) + 1];
  for (int v = 0; v < n; ++v) start[v + 1] += start[v];
  ScratchVector<int> corners(static_cast<size_t>(3) * m);
  ScratchVector<std::array<int, 2>> others(static_cast<size_t>(3) * m);
  {
    ScratchVector<int> cursor(start.begin(), start.end() - 1);
    for (int f = 0; f < m; ++f) {
      const int a = t(f, 0), b = t(f, 1), c = t(f, 2);
      const int ia = cursor[a]++, ib = cursor[b]++, ic = cursor[c]++;
      corners[ia] = 3 * f;
      others[ia] = {b, c};
      corners[ib] = 3 * f + 1;
      others[ib] = {c, a};
      corners[ic] = 3 * f + 2;
      others[ic] = {a, b};
    }
  }

  SharedUnionFind vertex_sets(n), boundary_sets(n);
  ScratchVector<char> on_boundary;
  on_boundary.assign(n, 0);
  int negative = 0, non_manifold_edges = 0, non_manifold_vertices = 0;
#pragma omp parallel reduction(+ : negative, non_manifold_edges, non_manifold_vertices)
  {
    // The two edges at v of each of its corners, as (other end << 32 | corner index << 1 | which
    // edge), sorted: by other end, then by corner, which is face order, so an edge's faces come
    // in the order of their slots and its weight is summed as the assembly sums it.
    std::vector<std::uint64_t> uses;
    std::vector<int> fans;  // a union-find over v's corners: faces sharing an edge at v
    auto fan_root = [&](int x) {
      while (fans[x] != x) x = fans[x] = fans[fans[x]];
      return x;
    };
#pragma omp for schedule(dynamic, 2048)
    for (int v = 0; v < n; ++v) {
      const int* own = corners.data() + start[v];
      const std::array<int, 2>* ends = others.data() + start[v];
      const int degree = start[v + 1] - start[v];
      uses.resize(2 * static_cast<size_t>(degree));
      for (int i = 0; i < degree; ++i)
        for (int e = 0; e < 2; ++e)
          uses[2 * i + e] = static_cast<std::uint64_t>(ends[i][e]) << 32 | (2u * i + e);
      // Insertion sort: a vertex has a handful of edges.
      for (size_t i = 1; i < uses.size(); ++i)
        for (size_t j = i; j > 0 && uses[j - 1] > uses[j]; --j) std::swap(uses[j - 1], uses[j]);
      fans.resize(degree);
      std::iota(fans.begin(), fans.end(), 0);
      int fan_count = degree;
      for (size_t i = 0, j; i < uses.size(); i = j) {
        const int u = static_cast<int>(uses[i] >> 32);
        const int first_fan = fan_root(static_cast<int>(uses[i] & 0xffffffffu) >> 1);
        // The edge to t(f, k + 1) is opposite corner k + 2, the one to t(f, k + 2) corner k + 1.
        auto opposite = [&](size_t use) {
          const int low = static_cast<int>(uses[use] & 0xffffffffu), c = own[low >> 1];
          return 3 * (c / 3) + (c % 3 + ((low & 1) ? 1 : 2)) % 3;
        };
        bool maybe_negative = false;
        for (j = i; j < uses.size() && static_cast<int>(uses[j] >> 32) == u; ++j) {
          const int fan = fan_root(static_cast<int>(uses[j] & 0xffffffffu) >> 1);
          if (fan != first_fan) {
            fans[std::max(fan, first_fan)] = std::min(fan, first_fan);
            --fan_count;
          }
          if (u > v) {
            const int slot = opposite(j);
            maybe_negative |= obtuse[slot / 3] == slot % 3;
          }
        }
        const size_t faces = j - i;
        if (faces == 1) on_boundary[v] = 1;
        if (u < v) continue;  // the edge is counted at its lower end
        vertex_sets.unite(v, u);
        if (faces == 1) boundary_sets.unite(v, u);
        if (faces > 2) ++non_manifold_edges;
        // A negative weight is a positive off-diagonal entry L_ij = -w_ij of the cotangent
        // Laplacian; a sum with no negative half cotangent in it is not negative.
        if (maybe_negative) {
          double weight = 0.0;
          for (size_t e = i; e < j; ++e) weight += half_cot[opposite(e)];
          if (-weight > kNegativeWeight) ++negative;
        }
      }
      if (fan_count > 1) ++non_manifold_vertices;
    }
  }
  r.negative_cotan_weights = negative;
  r.non_manifold_edges = non_manifold_edges;
  r.non_manifold_vertices = non_manifold_vertices;
  r.components = vertex_sets.count_roots([](int) { return true; });
  r.boundary_loops = boundary_sets.count_roots([&](int v) { return on_boundary[v] != 0; });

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
