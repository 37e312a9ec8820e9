#include "lapmesh/clean.h"

#include <vector>

namespace lapmesh {

Mesh clean_mesh(const Mesh& mesh, CleaningStats* stats) {
  const int n = mesh.vertex_count();
  std::vector<int> kept_faces;
  kept_faces.reserve(mesh.face_count());
  std::vector<char> used(n, 0);
  for (int f = 0; f < mesh.face_count(); ++f) {
    const int a = mesh.triangles(f, 0), b = mesh.triangles(f, 1), c = mesh.triangles(f, 2);
    if (a == b || b == c || a == c) continue;
    kept_faces.push_back(f);
    used[a] = used[b] = used[c] = 1;
  }
  std::vector<int> new_id(n, -1);
  int next = 0;
  for (int v = 0; v < n; ++v)
    if (used[v]) new_id[v] = next++;

  Mesh out;
  out.positions.resize(next, 3);
  if (mesh.colors.rows() == n) out.colors.resize(next, 3);
  if (mesh.normals.rows() == n) out.normals.resize(next, 3);
  for (int v = 0; v < n; ++v) {
    if (new_id[v] < 0) continue;
    out.positions.row(new_id[v]) = mesh.positions.row(v);
    if (out.colors.rows()) out.colors.row(new_id[v]) = mesh.colors.row(v);
    if (out.normals.rows()) out.normals.row(new_id[v]) = mesh.normals.row(v);
  }
  out.triangles.resize(static_cast<Eigen::Index>(kept_faces.size()), 3);
  for (size_t i = 0; i < kept_faces.size(); ++i)
    for (int k = 0; k < 3; ++k) out.triangles(i, k) = new_id[mesh.triangles(kept_faces[i], k)];

  if (stats) {
    stats->removed_unreferenced_vertices = n - next;
    stats->removed_repeated_index_faces = mesh.face_count() - static_cast<int>(kept_faces.size());
  }
  return out;
}

}  // namespace lapmesh
