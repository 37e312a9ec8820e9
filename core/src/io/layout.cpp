#include "lapmesh/io/layout.h"

namespace lapmesh {

Eigen::VectorXi layout_vertex_ids(const Mesh& mesh) {
  if (!mesh.layout) return {};
  const int n = mesh.layout->vertex_count;
  // Welded vertices beyond 2^24 would not survive _WELDED_ID's float32 (gltf_write.cpp).
  if (mesh.vertex_count() > (1 << 24)) return {};
  if (mesh.input_vertex_ids.size() == 0)
    return mesh.vertex_count() == n ? Eigen::VectorXi(Eigen::VectorXi::LinSpaced(n, 0, n - 1))
                                    : Eigen::VectorXi();
  if (mesh.input_vertex_ids.size() != n) return {};
  for (int v = 0; v < n; ++v)
    if (mesh.input_vertex_ids[v] < -1 || mesh.input_vertex_ids[v] >= mesh.vertex_count()) return {};
  return mesh.input_vertex_ids;
}

}  // namespace lapmesh
