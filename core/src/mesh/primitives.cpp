#include "lapmesh/primitives.h"

#include <algorithm>
#include <random>
#include <unordered_map>
#include <vector>

namespace lapmesh {

Mesh subdivide_midpoint(const Mesh& mesh) {
  const int n = mesh.vertex_count(), m = mesh.face_count();
  std::unordered_map<long long, int> midpoint;
  midpoint.reserve(static_cast<size_t>(m) * 2);
  std::vector<Eigen::Vector3d> positions;
  positions.reserve(static_cast<size_t>(n) + static_cast<size_t>(m) * 3 / 2 + 8);
  for (int v = 0; v < n; ++v) positions.emplace_back(mesh.positions.row(v));
  auto middle = [&](int a, int b) {
    const long long key = static_cast<long long>(std::min(a, b)) * (1LL << 32) + std::max(a, b);
    auto [it, inserted] = midpoint.try_emplace(key, static_cast<int>(positions.size()));
    if (inserted) positions.push_back(0.5 * (positions[a] + positions[b]));
    return it->second;
  };
  Mesh out;
  out.triangles.resize(static_cast<Eigen::Index>(m) * 4, 3);
  for (int f = 0; f < m; ++f) {
    const int a = mesh.triangles(f, 0), b = mesh.triangles(f, 1), c = mesh.triangles(f, 2);
    const int ab = middle(a, b), bc = middle(b, c), ca = middle(c, a);
    out.triangles.row(4 * f + 0) << a, ab, ca;
    out.triangles.row(4 * f + 1) << ab, b, bc;
    out.triangles.row(4 * f + 2) << ca, bc, c;
    out.triangles.row(4 * f + 3) << ab, bc, ca;
  }
  out.positions.resize(static_cast<Eigen::Index>(positions.size()), 3);
  for (size_t v = 0; v < positions.size(); ++v) out.positions.row(v) = positions[v];
  return out;
}

Mesh icosphere(int subdivisions) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  Mesh mesh;
  mesh.positions.resize(12, 3);
  mesh.positions << -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, 0, 0, -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t,
      t, 0, -1, t, 0, 1, -t, 0, -1, -t, 0, 1;
  mesh.triangles.resize(20, 3);
  mesh.triangles << 0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2,
      10, 7, 6, 7, 1, 8, 3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10,
      8, 6, 7, 9, 8, 1;
  mesh.positions.rowwise().normalize();
  for (int s = 0; s < subdivisions; ++s) {
    mesh = subdivide_midpoint(mesh);
    mesh.positions.rowwise().normalize();
  }
  return mesh;
}

Mesh planar_grid(int nx, int ny, double jitter, unsigned seed) {
  Mesh mesh;
  mesh.positions.resize(static_cast<Eigen::Index>(nx + 1) * (ny + 1), 3);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> offset(-jitter, jitter);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const bool interior = i > 0 && i < nx && j > 0 && j < ny;
      const double dx = interior ? offset(rng) : 0.0, dy = interior ? offset(rng) : 0.0;
      mesh.positions.row(j * (nx + 1) + i) << (i + dx) / nx, (j + dy) / ny, 0.0;
    }
  mesh.triangles.resize(static_cast<Eigen::Index>(nx) * ny * 2, 3);
  int f = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      if ((i + j) % 2 == 0) {
        mesh.triangles.row(f++) << a, b, d;
        mesh.triangles.row(f++) << a, d, c;
      } else {
        mesh.triangles.row(f++) << a, b, c;
        mesh.triangles.row(f++) << b, d, c;
      }
    }
  return mesh;
}

Mesh split_corners(const Mesh& mesh) {
  Mesh out;
  out.positions.resize(3 * mesh.face_count(), 3);
  out.triangles.resize(mesh.face_count(), 3);
  for (int f = 0; f < mesh.face_count(); ++f)
    for (int k = 0; k < 3; ++k) {
      out.positions.row(3 * f + k) = mesh.positions.row(mesh.triangles(f, k));
      out.triangles(f, k) = 3 * f + k;
    }
  return out;
}

}  // namespace lapmesh
