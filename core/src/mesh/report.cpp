#include "lapmesh/report.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

#include <omp.h>

#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "mesh/report_parts.h"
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

// mesh_report splits the faces into parts of at least this many faces, at most one per thread
// and at most kMaxParts (each part keeps a count per vertex).
constexpr long kFacesPerPart = 32768;
constexpr int kMaxParts = 8;

std::string plural(int count, const std::string& one, const std::string& many) {
  return std::to_string(count) + " " + (count == 1 ? one : many);
}

}  // namespace

MeshReport mesh_report(const Mesh& mesh, const CleaningStats& cleaning) {
  const long threads = std::min(omp_get_max_threads(), kMaxParts);
  return detail::mesh_report(
      mesh, cleaning, static_cast<int>(std::clamp(mesh.face_count() / kFacesPerPart, 1L, threads)));
}

namespace detail {

MeshReport mesh_report(const Mesh& mesh, const CleaningStats& cleaning, int parts) {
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

  // Positions are read through a row-major copy, one cache line per corner rather than three,
  // fetched a few faces ahead since faces name vertices all over the mesh.
  ScratchVector<double> xyz(static_cast<size_t>(3) * n);
#pragma omp parallel for schedule(static, 16384)
  for (int v = 0; v < n; ++v)
    for (int k = 0; k < 3; ++k) xyz[3 * static_cast<size_t>(v) + k] = mesh.positions(v, k);
  auto point = [&](int v) { return Eigen::Map<const Eigen::Vector3d>(xyz.data() + 3 * size_t(v)); };

  // The faces in parts, runs of whole faces in face order, one per thread: each part counts
  // its corners per vertex and later writes them into the vertex's list after the parts
  // before it, so every list is in face order whatever the number of parts.
  auto part_begin = [&](int p) { return static_cast<int>(static_cast<long>(m) * p / parts); };
  ScratchVector<int> cursors;  // parts × n: a part's corner count, then where its next goes
  cursors.assign(static_cast<size_t>(parts) * n, 0);

  // One pass over the faces for what the report needs of their geometry: degenerate or not, the
  // area (summed in face order below, as surface_area sums it) and which corners are obtuse
  // (u · w < 0 for the corner's edges u, w: every corner whose half cotangent is negative, the
  // only ones that can make an edge's weight negative), with the corner counts.
  ScratchVector<double> face_area(static_cast<size_t>(m));
  ScratchVector<std::uint8_t> obtuse(static_cast<size_t>(m));  // bit k: corner k
  constexpr int kAhead = 16;
  int degenerate = 0;
#pragma omp parallel for schedule(static, 1) num_threads(parts) reduction(+ : degenerate)
  for (int part = 0; part < parts; ++part) {
    int* count = cursors.data() + static_cast<size_t>(part) * n;
    const int end = part_begin(part + 1);
    for (int f = part_begin(part); f < end; ++f) {
      if (f + kAhead < end)
        for (int k = 0; k < 3; ++k) {
          __builtin_prefetch(xyz.data() + 3 * size_t(t(f + kAhead, k)));
          __builtin_prefetch(count + t(f + kAhead, k), 1);
        }
      const Eigen::Vector3d p[3] = {point(t(f, 0)), point(t(f, 1)), point(t(f, 2))};
      for (int k = 0; k < 3; ++k) ++count[t(f, k)];
      const double doubled_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
      if (detail::is_degenerate_face(p, doubled_area)) {
        ++degenerate;
        face_area[f] = 0.0;
        obtuse[f] = 0;
        continue;
      }
      face_area[f] = 0.5 * doubled_area;
      int corners = 0;
      for (int k = 0; k < 3; ++k)
        corners |= ((p[(k + 1) % 3] - p[k]).dot(p[(k + 2) % 3] - p[k]) < 0) << k;
      obtuse[f] = static_cast<std::uint8_t>(corners);
    }
  }
  r.degenerate_faces = degenerate;
  for (const double area : face_area) r.area += area;

  // Each vertex's corners in face order, by a counting sort: for the corner k of f at v, its
  // two other vertices t(f, k + 1), t(f, k + 2), and in a byte k and whether the edge to each
  // is opposite an obtuse corner (k + 2 and k + 1). All that follows is local to one
  // vertex and its corners, so it runs over the vertices in parallel; an edge is seen from
  // both ends and counted at its lower one.
  ScratchVector<int> start(static_cast<size_t>(n) + 1);
  {
    int total = 0;
    for (int v = 0; v < n; ++v) {
      start[v] = total;
      for (int part = 0; part < parts; ++part) {
        int& slot = cursors[static_cast<size_t>(part) * n + v];
        total += std::exchange(slot, total);
      }
    }
    start[n] = total;
  }
  ScratchVector<std::array<int, 2>> others(static_cast<size_t>(3) * m);
  ScratchVector<std::uint8_t> corner_bits(static_cast<size_t>(3) * m);
#pragma omp parallel for schedule(static, 1) num_threads(parts)
  for (int part = 0; part < parts; ++part) {
    int* cursor = cursors.data() + static_cast<size_t>(part) * n;
    const int end = part_begin(part + 1);
    for (int f = part_begin(part); f < end; ++f) {
      if (f + kAhead < end)
        for (int k = 0; k < 3; ++k) __builtin_prefetch(cursor + t(f + kAhead, k), 1);
      const int o = obtuse[f];
      for (int k = 0; k < 3; ++k) {
        const int next = (k + 1) % 3, last = (k + 2) % 3, at = cursor[t(f, k)]++;
        others[at] = {t(f, next), t(f, last)};
        corner_bits[at] =
            static_cast<std::uint8_t>(k | (o >> last & 1) << 2 | (o >> next & 1) << 3);
      }
    }
  }
  // The half cotangent a corner's face gives its edge to others[at][e], recomputed from the
  // face's corners in their order (as the first pass had them): only for an edge with an obtuse
  // corner opposite it, so few are.
  auto half_cot = [&](int v, size_t at, int e) {
    const int k = corner_bits[at] & 3;
    Eigen::Vector3d p[3];
    p[k] = point(v);
    p[(k + 1) % 3] = point(others[at][0]);
    p[(k + 2) % 3] = point(others[at][1]);
    const double doubled_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    if (detail::is_degenerate_face(p, doubled_area)) return 0.0;
    double face[3];
    detail::face_half_cotangents(p, doubled_area, face);
    return face[(k + (e == 0 ? 2 : 1)) % 3];
  };

  SharedUnionFind vertex_sets(n), boundary_sets(n);
  ScratchVector<char> on_boundary;
  on_boundary.assign(n, 0);
  int negative = 0, non_manifold_edges = 0, non_manifold_vertices = 0;
#pragma omp parallel reduction(+ : negative, non_manifold_edges, non_manifold_vertices)
  {
    // v's edges, in the order first met: the other end, how many of v's corners use it, the
    // first of them, and whether one is opposite an obtuse corner; found through a small
    // open-addressing table of their indices, so a vertex's work grows with its degree only.
    struct Edge {
      int other, uses, first_corner;
      bool maybe_negative;
    };
    std::vector<Edge> edges;
    std::vector<int> table;
    std::vector<int> fans;  // a union-find over v's corners: faces sharing an edge at v
    auto fan_root = [&](int x) {
      while (fans[x] != x) x = fans[x] = fans[fans[x]];
      return x;
    };
#pragma omp for schedule(dynamic, 2048)
    for (int v = 0; v < n; ++v) {
      const size_t first = start[v];
      const int degree = start[v + 1] - start[v];
      const int bits = std::bit_width(static_cast<unsigned>(4 * degree) | 7u);
      const unsigned mask = (1u << bits) - 1;
      table.assign(mask + 1, -1);
      edges.clear();
      fans.resize(degree);
      std::iota(fans.begin(), fans.end(), 0);
      int fan_count = degree;
      for (int i = 0; i < degree; ++i) {
        const std::uint8_t flags = corner_bits[first + i];
        for (int e = 0; e < 2; ++e) {
          const int u = others[first + i][e];
          const bool opposite_obtuse = (flags >> (2 + e)) & 1;
          unsigned slot = (static_cast<unsigned>(u) * 0x9E3779B1u) >> (32 - bits);
          while (table[slot] >= 0 && edges[table[slot]].other != u) slot = (slot + 1) & mask;
          if (table[slot] < 0) {
            table[slot] = static_cast<int>(edges.size());
            edges.push_back({u, 1, i, opposite_obtuse});
            continue;
          }
          Edge& edge = edges[table[slot]];
          ++edge.uses;
          edge.maybe_negative |= opposite_obtuse;
          const int a = fan_root(edge.first_corner), b = fan_root(i);
          if (a != b) {
            fans[std::max(a, b)] = std::min(a, b);
            --fan_count;
          }
        }
      }
      if (fan_count > 1) ++non_manifold_vertices;
      for (const Edge& edge : edges) {
        if (edge.uses == 1) on_boundary[v] = 1;
        if (edge.other < v) continue;  // the edge is counted at its lower end
        vertex_sets.unite(v, edge.other);
        if (edge.uses == 1) boundary_sets.unite(v, edge.other);
        if (edge.uses > 2) ++non_manifold_edges;
        // A negative weight is a positive off-diagonal entry L_ij = -w_ij of the cotangent
        // Laplacian; a sum with no negative half cotangent in it is not negative. Summed in
        // face order, as the assembly sums it.
        if (edge.maybe_negative) {
          double weight = 0.0;
          for (int i = edge.first_corner; i < degree; ++i)
            for (int e = 0; e < 2; ++e)
              if (others[first + i][e] == edge.other) weight += half_cot(v, first + i, e);
          if (-weight > kNegativeWeight) ++negative;
        }
      }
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

}  // namespace detail
}  // namespace lapmesh
