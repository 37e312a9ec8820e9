#pragma once
// Internal: the one assembly of L = D - W from per-face edge weights, shared by the cotangent,
// graph and robust Laplacians.
#include <algorithm>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace lapmesh::detail {

// Assembles L = D - W directly in compressed column form. setFromTriplets would need 12 triplets
// per face and a global sort; here each column is a short list (one entry per incident face edge)
// sorted and merged locally, which is several times faster and parallel over columns.
// edge_weight(f, k) is the weight face f gives its edge opposite corner k; with unit_weights
// every edge gets weight 1 however many faces share it.
template <class EdgeWeight>
Eigen::SparseMatrix<double> assemble_laplacian(const Eigen::MatrixX3i& triangles, int n,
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

}  // namespace lapmesh::detail
