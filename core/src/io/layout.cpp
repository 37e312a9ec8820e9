#include "lapmesh/io/layout.h"

namespace lapmesh {

Eigen::VectorXi layout_vertex_ids(const Mesh& mesh) {
  if (!mesh.layout) return {};
  const int n = mesh.layout->vertex_count;
  if (mesh.input_vertex_ids.size() == 0)
    return mesh.vertex_count() == n ? Eigen::VectorXi(Eigen::VectorXi::LinSpaced(n, 0, n - 1))
                                    : Eigen::VectorXi();
  if (mesh.input_vertex_ids.size() != n) return {};
  for (int v = 0; v < n; ++v)
    if (mesh.input_vertex_ids[v] < -1 || mesh.input_vertex_ids[v] >= mesh.vertex_count()) return {};
  return mesh.input_vertex_ids;
}

std::vector<uint16_t> welded_id_pairs(const Eigen::Ref<const Eigen::VectorXi>& ids) {
  std::vector<uint16_t> out(2 * static_cast<size_t>(ids.size()));
  for (Eigen::Index v = 0; v < ids.size(); ++v) {
    const auto id = static_cast<uint32_t>(ids[v]);  // -1 becomes 0xFFFFFFFF
    out[2 * static_cast<size_t>(v)] = static_cast<uint16_t>(id & 0xFFFFu);
    out[2 * static_cast<size_t>(v) + 1] = static_cast<uint16_t>(id >> 16);
  }
  return out;
}

}  // namespace lapmesh
