// The input's layout (lapmesh/io/layout.h) of a glTF or GLB: its triangle primitives, with their
// materials, TEXCOORD_n and COLOR_n, and the materials' textures, samplers and images, flattened
// into one GLB. Every reference, attribute and image is checked here (images: PNG or JPEG, and
// not larger than a viewer should be asked to decode).
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "io/gltf_internal.h"
#include "lapmesh/error.h"

namespace lapmesh::io {
namespace {

class LayoutWriter {
 public:
  LayoutWriter(const tinygltf::Model& model, const std::vector<std::string>& images,
               const std::vector<LayoutPrimitive>& layout, const std::vector<double>& positions,
               const std::vector<int>& triangles, const char* what)
      : model_(model),
        images_(images),
        layout_(layout),
        positions_(positions),
        triangles_(triangles),
        what_(what) {}

  // The layout as GLB bytes, every reference and image checked first.
  std::string glb() const {
    check_references();
    GlbBuilder glb;
    tinygltf::Model& out = glb.model();
    out.materials = model_.materials;
    out.textures = model_.textures;
    out.samplers = model_.samplers;
    for (const std::string& name : model_.extensionsUsed)
      if (name != kDracoExtension) out.extensionsUsed.push_back(name);
    for (const std::string& name : model_.extensionsRequired)
      if (name != kDracoExtension) out.extensionsRequired.push_back(name);
    for (size_t i = 0; i < model_.images.size(); ++i) {
      const std::string bytes = i < images_.size() ? images_[i] : std::string();
      tinygltf::Image image;
      image.name = model_.images[i].name;
      image.mimeType = image_type(bytes, i);
      image.bufferView = glb.add_view(bytes.data(), bytes.size(), 0);
      out.images.push_back(std::move(image));
    }
    std::vector<tinygltf::Primitive> primitives;
    for (const LayoutPrimitive& kept : layout_) {
      tinygltf::Primitive primitive;
      check_index(kept.material, model_.materials.size(), "a primitive's material");
      primitive.material = kept.material;
      const size_t n = static_cast<size_t>(kept.vertex_count);
      std::vector<float> positions(3 * n);
      std::vector<double> min(3, std::numeric_limits<double>::infinity());
      std::vector<double> max(3, -std::numeric_limits<double>::infinity());
      for (size_t i = 0; i < 3 * n; ++i) {
        positions[i] = static_cast<float>(positions_[3 * static_cast<size_t>(kept.base) + i]);
        min[i % 3] = std::min(min[i % 3], static_cast<double>(positions[i]));
        max[i % 3] = std::max(max[i % 3], static_cast<double>(positions[i]));
      }
      primitive.attributes["POSITION"] = glb.add_accessor(
          glb.add_view(positions.data(), positions.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
          TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n, min, max);
      std::vector<VertexAttribute> attributes = kept.decoded;
      for (const auto& [name, accessor] : kept.attributes)
        attributes.push_back(attribute_values(name, accessor));
      for (VertexAttribute& attribute : attributes) {
        check_values(kept, attribute);
        const std::vector<float>& values = attribute.values;
        primitive.attributes[attribute.name] = glb.add_accessor(
            glb.add_view(values.data(), values.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
            TINYGLTF_COMPONENT_TYPE_FLOAT,
            attribute.components == 2   ? TINYGLTF_TYPE_VEC2
            : attribute.components == 3 ? TINYGLTF_TYPE_VEC3
                                        : TINYGLTF_TYPE_VEC4,
            n);
      }
      std::vector<uint32_t> indices(kept.index_count);
      for (size_t i = 0; i < kept.index_count; ++i)
        indices[i] = static_cast<uint32_t>(triangles_[kept.first_index + i] - kept.base);
      primitive.indices = glb.add_accessor(
          glb.add_view(indices.data(), indices.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
          TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size());
      primitives.push_back(std::move(primitive));
    }
    return glb.finish(std::move(primitives));
  }

 private:
  // An attribute's accessor as float32 values.
  VertexAttribute attribute_values(const std::string& name, int accessor) const {
    const AccessorView view = accessor_view(model_, accessor, name.c_str(), what_);
    VertexAttribute out{name, -1, view.components, {}};
    out.values.resize(view.count * static_cast<size_t>(view.components));
    for (size_t v = 0; v < view.count; ++v)
      for (int k = 0; k < view.components; ++k)
        out.values[v * view.components + k] = static_cast<float>(accessor_component(view, v, k));
    return out;
  }

  // An attribute of a layout primitive checked (VEC2 texture coordinates, VEC3 or VEC4 colours,
  // one per vertex, finite), colours clamped to [0, 1].
  void check_values(const LayoutPrimitive& primitive, VertexAttribute& attribute) const {
    const std::string& name = attribute.name;
    const bool color = name.rfind("COLOR_", 0) == 0;
    const int components = attribute.components;
    if (attribute.values.size() != static_cast<size_t>(primitive.vertex_count) * components ||
        (color ? components != 3 && components != 4 : components != 2))
      fail(name + " must be " + (color ? "VEC3 or VEC4" : "VEC2") + " with one entry per vertex");
    for (size_t i = 0; i < attribute.values.size(); ++i) {
      float& value = attribute.values[i];
      if (!std::isfinite(value))
        fail(name + " has a non-finite value at vertex " + std::to_string(i / components));
      if (color) value = std::clamp(value, 0.0f, 1.0f);
    }
  }

  void check_index(int index, size_t count, const std::string& what) const {
    if (index < -1 || index >= static_cast<int>(count))
      fail(what + " " + std::to_string(index) + " out of range (" + std::to_string(count) + ")");
  }

  // Materials refer to textures, textures to images and samplers: every reference is checked
  // here, so that the layout never holds one a viewer would follow out of range.
  void check_references() const {
    for (const tinygltf::Material& material : model_.materials) {
      const auto& pbr = material.pbrMetallicRoughness;
      for (int texture : {pbr.baseColorTexture.index, pbr.metallicRoughnessTexture.index,
                          material.normalTexture.index, material.occlusionTexture.index,
                          material.emissiveTexture.index})
        check_index(texture, model_.textures.size(), "a material's texture");
    }
    for (const tinygltf::Texture& texture : model_.textures) {
      check_index(texture.source, model_.images.size(), "a texture's image");
      check_index(texture.sampler, model_.samplers.size(), "a texture's sampler");
    }
  }

  // The MIME type of image i, PNG or JPEG (what glTF 2.0 allows without extensions), from its
  // bytes; refuses other data and images larger than a viewer should be asked to decode.
  std::string image_type(const std::string& bytes, size_t i) const {
    const std::string name = "image " + std::to_string(i);
    auto u8 = [&](size_t at) {
      return static_cast<unsigned>(static_cast<unsigned char>(bytes[at]));
    };
    auto check_size = [&](unsigned width, unsigned height) {
      if (width == 0 || height == 0 || width > kMaxImageSide || height > kMaxImageSide)
        fail(name + " is " + std::to_string(width) + " x " + std::to_string(height) +
             " pixels; images may have at most " + std::to_string(kMaxImageSide) +
             " pixels a side");
    };
    if (bytes.size() >= 24 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0) {
      check_size(u8(16) << 24 | u8(17) << 16 | u8(18) << 8 | u8(19),
                 u8(20) << 24 | u8(21) << 16 | u8(22) << 8 | u8(23));
      return "image/png";
    }
    if (bytes.size() >= 4 && u8(0) == 0xFF && u8(1) == 0xD8) {
      // The frame header (SOFn, n != 4, 8, 12) holds the size; segments before it are skipped.
      for (size_t at = 2; at + 9 < bytes.size();) {
        if (u8(at) != 0xFF) break;
        const unsigned marker = u8(at + 1);
        const size_t length = u8(at + 2) << 8 | u8(at + 3);
        if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 &&
            marker != 0xCC) {
          check_size(u8(at + 7) << 8 | u8(at + 8), u8(at + 5) << 8 | u8(at + 6));
          return "image/jpeg";
        }
        at += 2 + length;
      }
      fail(name + " is a JPEG without a frame header");
    }
    fail(name + (bytes.empty() ? " has no data" : " is neither PNG nor JPEG"));
  }

  static constexpr unsigned kMaxImageSide = 16384;

  [[noreturn]] void fail(const std::string& message) const {
    throw InputError(std::string(what_) + ": " + message);
  }

  const tinygltf::Model& model_;
  const std::vector<std::string>& images_;
  const std::vector<LayoutPrimitive>& layout_;
  const std::vector<double>& positions_;
  const std::vector<int>& triangles_;
  const char* what_;
};

}  // namespace

std::string layout_glb(const tinygltf::Model& model, const std::vector<std::string>& images,
                       const std::vector<LayoutPrimitive>& primitives,
                       const std::vector<double>& positions, const std::vector<int>& triangles,
                       const char* what) {
  return LayoutWriter(model, images, primitives, positions, triangles, what).glb();
}

}  // namespace lapmesh::io
