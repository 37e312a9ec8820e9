#pragma once
// What the glTF reader (gltf_read.cpp), its layout writer (gltf_layout.cpp), the writer
// (gltf_write.cpp) and Draco patching (gltf_draco.cpp) share.
#include <tiny_gltf.h>

#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "io/formats_internal.h"
#include "lapmesh/error.h"

namespace lapmesh::io {

inline constexpr const char* kDracoExtension = "KHR_draco_mesh_compression";

// tinygltf 2.7 rejects an indices accessor without a bufferView, which is exactly how
// KHR_draco_mesh_compression primitives are written (the indices come from the Draco payload).
// Returns the bytes with such primitives' "indices" dropped: the input itself when nothing changes.
std::string without_draco_indices(std::string_view bytes, bool binary);

// Compresses every primitive of model (uint32 indices, float attributes) with Draco:
// POSITION (position_bits), NORMAL, TEXCOORD_n and COLOR_n go into the extension's payload, other
// attributes stay as they are (uncompressed, as the extension allows), and buffer 0 keeps only
// the bufferViews still referred to.
void compress_with_draco(tinygltf::Model& model, int position_bits);

// Parses glTF (binary = false) or GLB bytes into model without opening any file and without
// decoding images: each image's encoded bytes are returned in images (by image index; empty for
// an image without data). Throws InputError naming `what` for anything unreadable.
void load_gltf_model(std::string_view bytes, bool binary, const char* what, tinygltf::Model& model,
                     std::vector<std::string>& images);

// The bytes and layout behind an accessor, checked to lie inside its buffer.
struct AccessorView {
  const unsigned char* data = nullptr;
  size_t stride = 0;
  size_t count = 0;
  int components = 0;
  int component_type = 0;
  bool normalized = false;
};

// Accessor `index` of model (`role`, e.g. "POSITION", names it in messages), checked: in range,
// not sparse, of a valid type, inside its bufferView and buffer. Throws InputError naming `what`.
AccessorView accessor_view(const tinygltf::Model& model, int index, const char* role,
                           const char* what);

// Component k of an element as a double (normalized integers mapped to [0, 1] or [-1, 1]).
double accessor_component(const AccessorView& view, size_t element, int k);

// One triangle primitive as read: its material, its vertices [base, base + vertex_count) and
// triangles (index_count ints of the mesh's triangles from first_index), its TEXCOORD_n and
// COLOR_n accessors, or for a Draco primitive their decoded values.
struct LayoutPrimitive {
  int material;
  int base;
  int vertex_count;
  size_t first_index;
  size_t index_count;
  std::vector<std::pair<std::string, int>> attributes;
  std::vector<VertexAttribute> decoded;
};

// The input's layout (lapmesh/io/layout.h) as one GLB: model's materials, textures, samplers and
// images (`images`: their encoded bytes by index), one primitive per entry of `primitives` with
// its positions from `positions` (3 doubles per vertex, in scene coordinates) and its triangles
// from `triangles`. Checks every reference, attribute and image; throws InputError naming `what`.
std::string layout_glb(const tinygltf::Model& model, const std::vector<std::string>& images,
                       const std::vector<LayoutPrimitive>& primitives,
                       const std::vector<double>& positions, const std::vector<int>& triangles,
                       const char* what);

// The model as GLB bytes (its buffer 0 becomes the BIN chunk).
inline std::string write_model(tinygltf::Model& model) {
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, out, false, true))
    throw ParameterError("GLB: writing failed");
  return std::move(out).str();
}

// Appends bytes to buffer 0 as a new bufferView (4-byte aligned, as accessors require); returns
// its index.
inline int append_view(tinygltf::Model& model, const void* data, size_t size, int target) {
  std::vector<unsigned char>& bytes = model.buffers[0].data;
  bytes.resize((bytes.size() + 3) / 4 * 4, 0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = bytes.size();
  view.byteLength = size;
  view.target = target;
  const auto* begin = static_cast<const unsigned char*>(data);
  bytes.insert(bytes.end(), begin, begin + size);
  model.bufferViews.push_back(view);
  return static_cast<int>(model.bufferViews.size() - 1);
}

inline int append_accessor(tinygltf::Model& model, int view, int component_type, int type,
                           size_t count, std::vector<double> min = {},
                           std::vector<double> max = {}) {
  tinygltf::Accessor accessor;
  accessor.bufferView = view;
  accessor.componentType = component_type;
  accessor.type = type;
  accessor.count = count;
  accessor.minValues = std::move(min);
  accessor.maxValues = std::move(max);
  model.accessors.push_back(accessor);
  return static_cast<int>(model.accessors.size() - 1);
}

// Builds a GLB of one node and one mesh.
class GlbBuilder {
 public:
  GlbBuilder() {
    model_.asset.version = "2.0";
    model_.asset.generator = "lapmesh";
    model_.buffers.emplace_back();
  }

  int add_view(const void* data, size_t size, int target) {
    return append_view(model_, data, size, target);
  }
  int add_accessor(int view, int component_type, int type, size_t count,
                   std::vector<double> min = {}, std::vector<double> max = {}) {
    return append_accessor(model_, view, component_type, type, count, std::move(min),
                           std::move(max));
  }

  // The GLB of one node holding one mesh of these triangle primitives.
  std::string finish(std::vector<tinygltf::Primitive> primitives) {
    tinygltf::Mesh mesh;
    for (tinygltf::Primitive& primitive : primitives) {
      primitive.mode = TINYGLTF_MODE_TRIANGLES;
      mesh.primitives.push_back(std::move(primitive));
    }
    model_.meshes.push_back(std::move(mesh));
    tinygltf::Node node;
    node.mesh = 0;
    model_.nodes.push_back(node);
    tinygltf::Scene scene;
    scene.nodes.push_back(0);
    model_.scenes.push_back(scene);
    model_.defaultScene = 0;
    model_.buffers[0].data.resize((model_.buffers[0].data.size() + 3) / 4 * 4, 0);
    return write_model(model_);
  }

  tinygltf::Model& model() { return model_; }

 private:
  tinygltf::Model model_;
};

}  // namespace lapmesh::io
