#include "lapmesh/io/layout.h"

#include <vector>

#include "io/formats_internal.h"
#include "io/gltf_internal.h"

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

namespace io {

SourceLayout gltf_layout_as_obj(const SourceLayout& layout) {
  tinygltf::Model model;
  std::vector<std::string> images;
  load_gltf_model(layout.glb, true, "layout", model, images);
  if (model.meshes.size() != 1) throw ParameterError("GLB: the stored layout is damaged");
  SourceLayout out;
  out.vertex_count = layout.vertex_count;
  std::vector<double> texcoords;
  std::vector<int> corners, corner_texcoords;
  int base = 0;  // the primitive's first layout vertex: primitives hold consecutive vertices
  for (const tinygltf::Primitive& primitive : model.meshes[0].primitives) {
    const AccessorView positions =
        accessor_view(model, primitive.attributes.at("POSITION"), "POSITION", "layout");
    const AccessorView indices = accessor_view(model, primitive.indices, "indices", "layout");
    int first_texcoord = -1;  // vt id of the primitive's first vertex; -1 without TEXCOORD_0
    if (auto uv = primitive.attributes.find("TEXCOORD_0"); uv != primitive.attributes.end()) {
      const AccessorView view = accessor_view(model, uv->second, "TEXCOORD_0", "layout");
      if (view.count != positions.count || view.components != 2)
        throw ParameterError("GLB: the stored layout is damaged");
      first_texcoord = static_cast<int>(texcoords.size() / 2);
      // glTF puts the texture's origin at its top-left corner, OBJ at its bottom-left.
      for (size_t v = 0; v < view.count; ++v)
        texcoords.insert(texcoords.end(),
                         {accessor_component(view, v, 0), 1.0 - accessor_component(view, v, 1)});
    }
    for (size_t i = 0; i < indices.count; ++i) {
      const auto local = static_cast<int>(accessor_component(indices, i, 0));
      if (local < 0 || static_cast<size_t>(local) >= positions.count)
        throw ParameterError("GLB: the stored layout is damaged");
      corners.push_back(base + local);
      corner_texcoords.push_back(first_texcoord < 0 ? -1 : first_texcoord + local);
    }
    base += static_cast<int>(positions.count);
  }
  // The layout's primitives hold every vertex the reader read (a primitive without triangles adds
  // none, gltf_read.cpp); where they do not, vt ids would not line up: the mesh is written alone.
  if (base != layout.vertex_count) return {};
  out.texcoords = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>(
      texcoords.data(), static_cast<Eigen::Index>(texcoords.size() / 2), 2);
  const auto faces = static_cast<Eigen::Index>(corners.size() / 3);
  out.corners =
      Eigen::Map<Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(corners.data(), faces, 3);
  out.corner_texcoords = Eigen::Map<Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(
      corner_texcoords.data(), faces, 3);
  return out;
}

}  // namespace io
}  // namespace lapmesh
