#include "lapmesh/laplacian.h"

#include <algorithm>
#include <vector>

#include "lapmesh/error.h"

namespace lapmesh {
namespace {

constexpr double kDegenerateSine = 1e-12;

// Assembles L = D - W directly in compressed column form. setFromTriplets would need 12 triplets
// per face and a global sort; here each column is a short list (one entry per incident face edge)
// sorted and merged locally, which is several times faster and parallel over columns.
// edge_weight(f, k) is the weight face f gives its edge opposite corner k; with unit_weights
// every edge gets weight 1 however many faces share it.
template <class EdgeWeight>
Eigen::SparseMatrix<double> assemble(const Eigen::MatrixX3i& triangles, int n,
                                     EdgeWeight edge_weight, bool unit_weights) {
  const Eigen::Index m = triangles.rows();
  std::vector<Eigen::Index> start(static_cast<size_t>(n) + 1, 0);
  for (Eigen::Index f = 0; f < m; ++f)
    for (int k = 0; k < 3; ++k) start[triangles(f, k) + 1] += 2;
  for (int v = 0; v < n; ++v) start[v + 1] += start[v] + 1;  // +1: the diagonal entry

  struct Entry {
    int row;
    double weight;
  };
  std::vector<Entry> entries(static_cast<size_t>(start[n]));
  std::vector<Eigen::Index> cursor(start.begin(), start.end() - 1);
  for (int v = 0; v < n; ++v) entries[cursor[v]++] = {v, 0.0};
  for (Eigen::Index f = 0; f < m; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int i = triangles(f, (k + 1) % 3), j = triangles(f, (k + 2) % 3);
      const double w = unit_weights ? 1.0 : edge_weight(f, k);
      entries[cursor[i]++] = {j, w};
      entries[cursor[j]++] = {i, w};
    }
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

}  // namespace

LaplacianKind parse_laplacian_kind(std::string_view name) {
  if (name == "graph") return LaplacianKind::graph;
  if (name == "cotan") return LaplacianKind::cotan;
  throw ParameterError("unknown Laplacian '" + std::string(name) + "' (expected graph or cotan)");
}

const char* to_string(LaplacianKind kind) {
  return kind == LaplacianKind::graph ? "graph" : "cotan";
}

bool is_degenerate_triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                            const Eigen::Vector3d& c) {
  const double longest =
      std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
  return (b - a).cross(c - a).norm() <= kDegenerateSine * longest;
}

Eigen::SparseMatrix<double> graph_laplacian(const Eigen::MatrixX3i& triangles, int vertex_count) {
  return assemble(
      triangles, vertex_count, [](Eigen::Index, int) { return 1.0; }, true);
}

Eigen::SparseMatrix<double> cotan_laplacian(const Eigen::MatrixX3d& positions,
                                            const Eigen::MatrixX3i& triangles) {
  const Eigen::Index m = triangles.rows();
  // Half-cotangent of the angle at corner k of face f, computed once per face in parallel.
  Eigen::MatrixX3d half_cot(m, 3);
#pragma omp parallel for schedule(static, 8192)
  for (Eigen::Index f = 0; f < m; ++f) {
    const Eigen::Vector3d p[3] = {positions.row(triangles(f, 0)), positions.row(triangles(f, 1)),
                                  positions.row(triangles(f, 2))};
    if (is_degenerate_triangle(p[0], p[1], p[2])) {
      half_cot.row(f).setZero();
      continue;
    }
    const double doubled_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], w = p[(k + 2) % 3] - p[k];
      half_cot(f, k) = 0.5 * u.dot(w) / doubled_area;
    }
  }
  return assemble(
      triangles, static_cast<int>(positions.rows()),
      [&](Eigen::Index f, int k) { return half_cot(f, k); }, false);
}

Eigen::SparseMatrix<double> laplacian(LaplacianKind kind, const Eigen::MatrixX3d& positions,
                                      const Eigen::MatrixX3i& triangles) {
  if (kind == LaplacianKind::graph)
    return graph_laplacian(triangles, static_cast<int>(positions.rows()));
  return cotan_laplacian(positions, triangles);
}

}  // namespace lapmesh
