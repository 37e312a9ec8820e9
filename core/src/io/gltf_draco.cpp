// KHR_draco_mesh_compression in glTF: primitives' JSON patched so that tinygltf parses them, and
// a model's primitives compressed.
#include <nlohmann/json.hpp>

#include "io/glb_container.h"
#include "io/gltf_internal.h"

namespace lapmesh::io {

std::string without_draco_indices(std::string_view bytes, bool binary) {
  std::string_view json = bytes;
  GlbChunks chunks;
  if (binary) {
    chunks = split_glb(bytes);
    if (!chunks.complete) return std::string(bytes);
    json = chunks.json;
  }
  if (json.find(kDracoExtension) == std::string_view::npos) return std::string(bytes);
  nlohmann::json document = nlohmann::json::parse(json, nullptr, false);
  if (document.is_discarded() || !document.is_object() || !document.contains("meshes") ||
      !document["meshes"].is_array())
    return std::string(bytes);  // let tinygltf report the problem
  for (auto& mesh : document["meshes"]) {
    if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array())
      continue;
    for (auto& primitive : mesh["primitives"])
      if (primitive.is_object() && primitive.contains("extensions") &&
          primitive["extensions"].is_object() && primitive["extensions"].contains(kDracoExtension))
        primitive.erase("indices");
  }
  const std::string patched = document.dump();
  return binary ? join_glb(bytes, patched, chunks.rest) : patched;
}

}  // namespace lapmesh::io

namespace lapmesh::io {
namespace {

// The model's buffer 0 holding only the bufferViews that accessors and images still refer to,
// in their order.
void drop_unused_views(tinygltf::Model& model) {
  std::vector<int> new_index(model.bufferViews.size(), -1);
  for (const tinygltf::Accessor& accessor : model.accessors)
    if (accessor.bufferView >= 0) new_index.at(static_cast<size_t>(accessor.bufferView)) = 0;
  for (const tinygltf::Image& image : model.images)
    if (image.bufferView >= 0) new_index.at(static_cast<size_t>(image.bufferView)) = 0;
  std::vector<tinygltf::BufferView> views = std::move(model.bufferViews);
  std::vector<unsigned char> bytes = std::move(model.buffers[0].data);
  model.bufferViews.clear();
  model.buffers[0].data.clear();
  for (size_t i = 0; i < views.size(); ++i) {
    if (new_index[i] < 0) continue;
    const tinygltf::BufferView& view = views[i];
    if (view.buffer != 0 || view.byteOffset > bytes.size() ||
        view.byteLength > bytes.size() - view.byteOffset)
      throw ParameterError("GLB: the stored layout is damaged");
    new_index[i] = append_view(model, bytes.data() + view.byteOffset, view.byteLength, view.target);
    model.bufferViews.back().byteStride = view.byteStride;
  }
  for (tinygltf::Accessor& accessor : model.accessors)
    if (accessor.bufferView >= 0) accessor.bufferView = new_index[accessor.bufferView];
  for (tinygltf::Image& image : model.images)
    if (image.bufferView >= 0) image.bufferView = new_index[image.bufferView];
}

// An accessor's values, `columns` per element, as a row-major n x columns matrix.
Eigen::MatrixXd accessor_values(const tinygltf::Model& model, int index, const char* role) {
  const AccessorView view = accessor_view(model, index, role, "layout");
  Eigen::MatrixXd values(static_cast<Eigen::Index>(view.count), view.components);
  for (size_t e = 0; e < view.count; ++e)
    for (int k = 0; k < view.components; ++k)
      values(static_cast<Eigen::Index>(e), k) = accessor_component(view, e, k);
  return values;
}

}  // namespace

void compress_with_draco(tinygltf::Model& model, int position_bits) {
  struct Compressed {
    tinygltf::Primitive* primitive;
    std::string payload;
    tinygltf::Value::Object ids;
  };
  std::vector<Compressed> compressed;
  for (tinygltf::Mesh& mesh : model.meshes)
    for (tinygltf::Primitive& primitive : mesh.primitives) {
      Mesh part;
      const int position = primitive.attributes.at("POSITION");
      part.positions = accessor_values(model, position, "POSITION");
      const Eigen::MatrixXd corners = accessor_values(model, primitive.indices, "indices");
      part.triangles.resize(corners.rows() / 3, 3);
      for (Eigen::Index i = 0; i < part.triangles.size(); ++i)
        part.triangles(i / 3, i % 3) = static_cast<int>(corners(i, 0));
      Eigen::MatrixX3d normals;
      std::vector<VertexAttribute> others;
      for (const auto& [name, accessor] : primitive.attributes) {
        if (name == "NORMAL") normals = accessor_values(model, accessor, "NORMAL");
        if (name.rfind("TEXCOORD_", 0) != 0 && name.rfind("COLOR_", 0) != 0) continue;
        const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> values =
            accessor_values(model, accessor, name.c_str()).cast<float>();
        others.push_back({name, -1, static_cast<int>(values.cols()),
                          std::vector<float>(values.data(), values.data() + values.size())});
      }
      DracoAttributeIds ids;
      Compressed out{&primitive, encode_draco(part, normals, position_bits, &ids, &others), {}};
      // Accessors of compressed attributes have no bufferView, and POSITION's min and max are
      // those of the decoded (quantised) positions.
      const Mesh decoded = decode_draco(out.payload, ids);
      tinygltf::Accessor& positions = model.accessors.at(static_cast<size_t>(position));
      for (int k = 0; k < 3; ++k) {
        positions.minValues.at(k) = static_cast<float>(decoded.positions.col(k).minCoeff());
        positions.maxValues.at(k) = static_cast<float>(decoded.positions.col(k).maxCoeff());
      }
      out.ids["POSITION"] = tinygltf::Value(ids.position);
      if (ids.normal >= 0) out.ids["NORMAL"] = tinygltf::Value(ids.normal);
      for (const VertexAttribute& other : others) out.ids[other.name] = tinygltf::Value(other.id);
      for (const auto& [name, id] : out.ids) {
        tinygltf::Accessor& accessor = model.accessors.at(primitive.attributes.at(name));
        accessor.bufferView = -1;
        accessor.byteOffset = 0;
      }
      model.accessors.at(static_cast<size_t>(primitive.indices)).bufferView = -1;
      compressed.push_back(std::move(out));
    }
  drop_unused_views(model);
  for (Compressed& out : compressed) {
    tinygltf::Value::Object extension;
    extension["bufferView"] =
        tinygltf::Value(append_view(model, out.payload.data(), out.payload.size(), 0));
    extension["attributes"] = tinygltf::Value(std::move(out.ids));
    out.primitive->extensions[kDracoExtension] = tinygltf::Value(std::move(extension));
  }
  model.extensionsUsed.push_back(kDracoExtension);
  model.extensionsRequired.push_back(kDracoExtension);
}

}  // namespace lapmesh::io
