#pragma once
// Internal: the one assembly of L = D - W from per-face edge weights, shared by the cotangent,
// graph and robust Laplacians.
#include <algorithm>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "platform/memory.h"

namespace lapmesh::detail {

using lapmesh::ScratchVector;

// A face is degenerate when |(p1 - p0) x (p2 - p0)| <= kDegenerateSine × its longest edge²:
// zero area up to rounding (laplacian.h's is_degenerate_triangle).
constexpr double kDegenerateSine = 1e-12;

// is_degenerate_triangle(p[0], p[1], p[2]) given the doubled area |(p1 - p0) x (p2 - p0)|,
// for callers that need the area too and compute it once.
inline bool is_degenerate_face(const Eigen::Vector3d p[3], double doubled_area) {
  const double longest = std::max(
      {(p[1] - p[0]).squaredNorm(), (p[2] - p[1]).squaredNorm(), (p[0] - p[2]).squaredNorm()});
  return doubled_area <= kDegenerateSine * longest;
}

// Half the cotangent of the angle at corner k of face f (0 for a degenerate face): the weight
// the face gives its edge opposite k in the cotangent Laplacian. Computed in parallel over faces.
Eigen::MatrixX3d half_cotangents(const Eigen::MatrixX3d& positions,
                                 const Eigen::MatrixX3i& triangles);

// The same for one face with corners p[0..2] that is not degenerate (is_degenerate_triangle),
// given its doubled area |(p1 - p0) x (p2 - p0)|; callers that also need the area compute it once.
inline void face_half_cotangents(const Eigen::Vector3d p[3], double doubled_area,
                                 double half_cot[3]) {
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], w = p[(k + 2) % 3] - p[k];
    half_cot[k] = 0.5 * u.dot(w) / doubled_area;
  }
}

// An edge of the assembly: endpoints and weight.
struct WeightedEdge {
  int i, j;
  double weight;
};

// Assembles L = D - W directly in compressed column form from edge_count edges, edge(e) giving
// edge e (a WeightedEdge; called twice per edge). setFromTriplets would need 4 triplets per edge
// and a global sort; here each column is a short list (one entry per incident edge) sorted and
// merged locally, which is several times faster and parallel over columns. Edges joining the
// same pair add up (with unit_weights the pair gets weight 1 however many edges join it); an
// edge from a vertex to itself cancels (it adds w to the diagonal and -w to the same entry).
template <class Edge>
Eigen::SparseMatrix<double> assemble_edges(Eigen::Index edge_count, int n, Edge edge,
                                           bool unit_weights) {
  std::vector<Eigen::Index> start(static_cast<size_t>(n) + 1, 0);
  for (Eigen::Index e = 0; e < edge_count; ++e) {
    const WeightedEdge ij = edge(e);
    ++start[ij.i + 1];
    ++start[ij.j + 1];
  }
  for (int v = 0; v < n; ++v) start[v + 1] += start[v] + 1;  // +1: the diagonal entry

  struct Entry {
    int row;
    double weight;
  };
  ScratchVector<Entry> entries(static_cast<size_t>(start[n]));  // every entry written below
  std::vector<Eigen::Index> cursor(start.begin(), start.end() - 1);
  for (int v = 0; v < n; ++v) entries[cursor[v]++] = {v, 0.0};
  for (Eigen::Index e = 0; e < edge_count; ++e) {
    const WeightedEdge ij = edge(e);
    const double w = unit_weights ? 1.0 : ij.weight;
    entries[cursor[ij.i]++] = {ij.j, w};
    entries[cursor[ij.j]++] = {ij.i, w};
  }

  // Sort and merge each column in place; remember how many distinct rows it keeps.
  std::vector<Eigen::Index> kept(n);
#pragma omp parallel for schedule(static, 4096)
  for (int v = 0; v < n; ++v) {
    Entry* first = entries.data() + start[v];
    Entry* last = entries.data() + start[v + 1];
    std::sort(first, last, [](const Entry& a, const Entry& b) { return a.row < b.row; });
    Entry* out = first;
    double degree = 0.0;
    Entry* diagonal = nullptr;
    for (Entry* e = first; e != last;) {
      Entry merged{e->row, 0.0};
      for (; e != last && e->row == merged.row; ++e) merged.weight += e->weight;
      if (merged.row == v) {
        *out = merged;
        diagonal = out;
      } else {
        if (unit_weights) merged.weight = 1.0;
        degree += merged.weight;
        *out = {merged.row, -merged.weight};
      }
      ++out;
    }
    diagonal->weight = degree;
    kept[v] = out - first;
  }

  Eigen::SparseMatrix<double> L(n, n);
  Eigen::Index nnz = 0;
  for (int v = 0; v < n; ++v) nnz += kept[v];
  L.resizeNonZeros(nnz);
  Eigen::Index offset = 0;
  for (int v = 0; v < n; ++v) {
    L.outerIndexPtr()[v] = static_cast<int>(offset);
    for (Eigen::Index e = 0; e < kept[v]; ++e, ++offset) {
      L.innerIndexPtr()[offset] = entries[start[v] + e].row;
      L.valuePtr()[offset] = entries[start[v] + e].weight;
    }
  }
  L.outerIndexPtr()[n] = static_cast<int>(offset);
  return L;
}

// The same over the three edges of each triangle: edge_weight(f, k) is the weight face f gives
// its edge opposite corner k.
template <class EdgeWeight>
Eigen::SparseMatrix<double> assemble_laplacian(const Eigen::MatrixX3i& triangles, int n,
                                               EdgeWeight edge_weight, bool unit_weights) {
  return assemble_edges(
      3 * triangles.rows(), n,
      [&](Eigen::Index e) {
        const Eigen::Index f = e / 3;
        const int k = static_cast<int>(e % 3);
        return WeightedEdge{triangles(f, (k + 1) % 3), triangles(f, (k + 2) % 3),
                            unit_weights ? 1.0 : edge_weight(f, k)};
      },
      unit_weights);
}

}  // namespace lapmesh::detail
