// glTF 2.0 (JSON and GLB) reading through tinygltf: the file loaded without opening any other, the
// scene walked into one mesh, accessors read and checked; KHR_draco_mesh_compression through
// Draco. The input's layout (materials, textures, images, UVs) is written by gltf_layout.cpp.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "io/formats_internal.h"
#include "io/glb_container.h"
#include "io/gltf_internal.h"
#include "lapmesh/error.h"
#include "lapmesh/io/layout.h"

namespace lapmesh::io {
namespace {

// Uploads must be self-contained: no glTF may make the reader open files on this machine. The
// callbacks refuse every file and remember the first name asked for, for the error message.
struct ExternalFiles {
  std::string first;
};

bool refuse_file_exists(const std::string& name, void* user) {
  auto* files = static_cast<ExternalFiles*>(user);
  if (files->first.empty()) files->first = name;
  return false;
}
std::string keep_path(const std::string& path, void*) { return path; }
bool refuse_read(std::vector<unsigned char>*, std::string* err, const std::string& name,
                 void* user) {
  refuse_file_exists(name, user);
  if (err) *err = "external file '" + name + "' not allowed";
  return false;
}
bool refuse_write(std::string*, const std::string&, const std::vector<unsigned char>&, void*) {
  return false;
}
// Images are not decoded (the page's browser decodes them): their encoded bytes are kept for the
// layout. Called for images in bufferViews and in data: URIs alike.
bool keep_image_bytes(tinygltf::Image*, const int index, std::string*, std::string*, int, int,
                      const unsigned char* bytes, int size, void* user) {
  auto* images = static_cast<std::vector<std::string>*>(user);
  if (index < 0) return true;
  if (images->size() <= static_cast<size_t>(index)) images->resize(static_cast<size_t>(index) + 1);
  (*images)[static_cast<size_t>(index)].assign(reinterpret_cast<const char*>(bytes),
                                               static_cast<size_t>(size));
  return true;
}

// tinygltf parses JSON recursively (and copies parsed values recursively): a document nested
// thousands of levels deep overflows the stack. glTF's own structure needs fewer than ten levels;
// extras and extensions get room up to this depth.
constexpr int kMaxJsonDepth = 64;

// Refuses JSON text whose arrays and objects nest deeper than kMaxJsonDepth. Only the nesting is
// checked here; the parser still judges everything else.
void check_json_depth(std::string_view json, const char* what) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < json.size(); ++i) {
    const char c = json[i];
    if (in_string) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth)
        throw InputError(std::string(what) + ": the JSON nests deeper than " +
                         std::to_string(kMaxJsonDepth) + " levels");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

[[noreturn]] void fail(const char* what, const std::string& message) {
  throw InputError(std::string(what) + ": " + message);
}

class GltfReader {
 public:
  GltfReader(const tinygltf::Model& model, const std::vector<std::string>& images, const char* what)
      : model_(model), images_(images), what_(what) {}

  Mesh read() {
    if (model_.scenes.empty()) {
      // No scene: take every mesh as it is (a file that just stores geometry).
      for (size_t m = 0; m < model_.meshes.size(); ++m)
        add_mesh(static_cast<int>(m), Eigen::Matrix4d::Identity());
    } else {
      const int scene = model_.defaultScene >= 0 ? model_.defaultScene : 0;
      if (scene >= static_cast<int>(model_.scenes.size()))
        fail("the default scene " + std::to_string(scene) + " does not exist");
      std::vector<char> visited(model_.nodes.size(), 0);
      for (int node : model_.scenes[scene].nodes) add_node(node, visited);
    }
    if (triangles_.empty())
      fail("no triangle primitives in the default scene (" + std::to_string(primitives_seen_) +
           " primitives of other kinds)");
    Mesh mesh;
    const Eigen::Index n = static_cast<Eigen::Index>(positions_.size() / 3);
    mesh.positions = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(
        positions_.data(), n, 3);
    mesh.triangles = Eigen::Map<Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(
        triangles_.data(), static_cast<Eigen::Index>(triangles_.size() / 3), 3);
    if (any_color_)
      mesh.colors = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(
          colors_.data(), n, 3);
    if (worth_a_layout_) {
      auto layout = std::make_shared<SourceLayout>();
      layout->glb = layout_glb(model_, images_, layout_, positions_, triangles_, what_);
      layout->vertex_count = mesh.vertex_count();
      mesh.layout = std::move(layout);
    }
    return mesh;
  }

 private:
  [[noreturn]] void fail(const std::string& message) const {
    throw InputError(std::string(what_) + ": " + message);
  }

  static Eigen::Matrix4d local_transform(const tinygltf::Node& node) {
    Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
    if (node.matrix.size() == 16) {
      for (int i = 0; i < 16; ++i) transform(i % 4, i / 4) = node.matrix[i];  // column-major
      return transform;
    }
    Eigen::Affine3d trs = Eigen::Affine3d::Identity();
    if (node.translation.size() == 3)
      trs.translate(Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]));
    if (node.rotation.size() == 4) {
      Eigen::Quaterniond q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
      if (q.norm() > 0) trs.rotate(q.normalized());
    }
    if (node.scale.size() == 3)
      trs.scale(Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]));
    return trs.matrix();
  }

  // Walks the node tree from a root with an explicit stack: a deep hierarchy in a hostile file
  // must not overflow the call stack.
  void add_node(int root, std::vector<char>& visited) {
    std::vector<std::pair<int, Eigen::Matrix4d>> pending{{root, Eigen::Matrix4d::Identity()}};
    while (!pending.empty()) {
      const auto [index, parent] = pending.back();
      pending.pop_back();
      if (index < 0 || index >= static_cast<int>(model_.nodes.size()))
        fail("node index " + std::to_string(index) + " out of range (" +
             std::to_string(model_.nodes.size()) + " nodes)");
      // glTF node hierarchies are trees; a second visit means a cycle or a shared child.
      if (visited[index]) fail("node " + std::to_string(index) + " has more than one parent");
      visited[index] = 1;
      const tinygltf::Node& node = model_.nodes[index];
      const Eigen::Matrix4d transform = parent * local_transform(node);
      if (node.mesh >= 0) add_mesh(node.mesh, transform);
      for (auto child = node.children.rbegin(); child != node.children.rend(); ++child)
        pending.emplace_back(*child, transform);
    }
  }

  void add_mesh(int index, const Eigen::Matrix4d& transform) {
    if (index >= static_cast<int>(model_.meshes.size()))
      fail("mesh index " + std::to_string(index) + " out of range (" +
           std::to_string(model_.meshes.size()) + " meshes)");
    for (const tinygltf::Primitive& primitive : model_.meshes[index].primitives)
      add_primitive(primitive, transform);
  }

  void add_primitive(const tinygltf::Primitive& primitive, const Eigen::Matrix4d& transform) {
    ++primitives_seen_;
    const int mode = primitive.mode < 0 ? TINYGLTF_MODE_TRIANGLES : primitive.mode;
    if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
        mode != TINYGLTF_MODE_TRIANGLE_FAN)
      return;  // points and lines carry no surface

    Mesh part;
    std::vector<uint64_t> indices;
    std::vector<VertexAttribute> decoded;  // a Draco primitive's TEXCOORD_n and COLOR_n
    auto draco = primitive.extensions.find(kDracoExtension);
    if (draco != primitive.extensions.end()) {
      part = draco_part(draco->second, decoded);
      indices.reserve(static_cast<size_t>(part.triangles.size()));
      for (int f = 0; f < part.face_count(); ++f)
        for (int k = 0; k < 3; ++k) indices.push_back(static_cast<uint64_t>(part.triangles(f, k)));
    } else {
      auto position = primitive.attributes.find("POSITION");
      if (position == primitive.attributes.end()) fail("a primitive has no POSITION attribute");
      const AccessorView positions = accessor_view(model_, position->second, "POSITION", what_);
      if (positions.components != 3 || positions.component_type != TINYGLTF_COMPONENT_TYPE_FLOAT)
        fail("POSITION must be float VEC3");
      part.positions.resize(static_cast<Eigen::Index>(positions.count), 3);
      for (size_t v = 0; v < positions.count; ++v)
        for (int k = 0; k < 3; ++k)
          part.positions(static_cast<Eigen::Index>(v), k) = accessor_component(positions, v, k);
      auto color = primitive.attributes.find("COLOR_0");
      if (color != primitive.attributes.end()) {
        const AccessorView colors = accessor_view(model_, color->second, "COLOR_0", what_);
        if (colors.components < 3 || colors.count != positions.count)
          fail("COLOR_0 must be VEC3 or VEC4 with one entry per vertex");
        part.colors.resize(part.positions.rows(), 3);
        for (size_t v = 0; v < colors.count; ++v)
          for (int k = 0; k < 3; ++k)
            part.colors(static_cast<Eigen::Index>(v), k) = accessor_component(colors, v, k);
      }
      if (primitive.indices >= 0) {
        const AccessorView view = accessor_view(model_, primitive.indices, "indices", what_);
        if (view.components != 1 ||
            (view.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
             view.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
             view.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
          fail("indices must be unsigned byte, short or int scalars");
        indices.resize(view.count);
        for (size_t i = 0; i < view.count; ++i)
          indices[i] = static_cast<uint64_t>(accessor_component(
              AccessorView{view.data, view.stride, view.count, 1, view.component_type, false}, i,
              0));
      } else {
        indices.resize(positions.count);
        for (size_t i = 0; i < positions.count; ++i) indices[i] = i;
      }
    }

    const uint64_t vertex_count = static_cast<uint64_t>(part.positions.rows());
    for (size_t i = 0; i < indices.size(); ++i)
      if (indices[i] >= vertex_count)
        fail("index " + std::to_string(indices[i]) + " at position " + std::to_string(i) +
             " out of range (" + std::to_string(vertex_count) + " vertices in the primitive)");
    if (positions_.size() / 3 + vertex_count >
        static_cast<uint64_t>(std::numeric_limits<int>::max()))
      fail("too many vertices");

    // The primitive's triangles, on the vertices it adds after the mesh's. A mirroring transform
    // turns counter-clockwise faces clockwise: two corners are swapped back. In strips and fans a
    // triangle with a repeated index is the zero-area join between runs, not a face: dropped, as
    // PLY's tristrips are.
    const bool mirrored = transform.topLeftCorner<3, 3>().determinant() < 0;
    const int base = static_cast<int>(positions_.size() / 3);
    const size_t first_index = triangles_.size();
    auto add_triangle = [&](uint64_t a, uint64_t b, uint64_t c) {
      if (mode != TINYGLTF_MODE_TRIANGLES && (a == b || b == c || a == c)) return;
      if (mirrored) std::swap(b, c);
      triangles_.insert(triangles_.end(), {base + static_cast<int>(a), base + static_cast<int>(b),
                                           base + static_cast<int>(c)});
    };
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      for (size_t i = 0; i + 2 < indices.size(); i += 3)
        add_triangle(indices[i], indices[i + 1], indices[i + 2]);
    } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
      for (size_t i = 0; i + 2 < indices.size(); ++i)
        if (i % 2 == 0)
          add_triangle(indices[i], indices[i + 1], indices[i + 2]);
        else
          add_triangle(indices[i], indices[i + 2], indices[i + 1]);
    } else {
      for (size_t i = 1; i + 1 < indices.size(); ++i)
        add_triangle(indices[0], indices[i], indices[i + 1]);
    }
    // A primitive without triangles (a strip or fan of fewer than three indices, or of joins
    // only) carries no surface, as points and lines do: none of its vertices is read, so that the
    // mesh's vertices and the layout's (gltf_layout.cpp) stay one list.
    if (triangles_.size() == first_index) return;

    for (Eigen::Index v = 0; v < part.positions.rows(); ++v) {
      const Eigen::Vector4d p(part.positions(v, 0), part.positions(v, 1), part.positions(v, 2),
                              1.0);
      const Eigen::Vector4d q = transform * p;
      positions_.insert(positions_.end(), {q[0], q[1], q[2]});
    }
    if (part.colors.rows() == part.positions.rows()) {
      if (!any_color_) colors_.assign(static_cast<size_t>(base) * 3, 1.0);
      any_color_ = true;
      for (Eigen::Index v = 0; v < part.colors.rows(); ++v)
        colors_.insert(colors_.end(), {part.colors(v, 0), part.colors(v, 1), part.colors(v, 2)});
    } else if (any_color_) {
      colors_.insert(colors_.end(), static_cast<size_t>(part.positions.rows()) * 3, 1.0);
    }
    LayoutPrimitive kept{primitive.material,
                         base,
                         static_cast<int>(vertex_count),
                         first_index,
                         triangles_.size() - first_index,
                         {},
                         std::move(decoded)};
    // A Draco primitive's attributes that its payload does not hold are stored as usual.
    auto in_payload = [&](const std::string& name) {
      return std::any_of(kept.decoded.begin(), kept.decoded.end(),
                         [&](const VertexAttribute& a) { return a.name == name; });
    };
    for (const auto& [name, accessor] : primitive.attributes)
      if ((name.rfind("TEXCOORD_", 0) == 0 || name.rfind("COLOR_", 0) == 0) && !in_payload(name))
        kept.attributes.emplace_back(name, accessor);
    if (kept.material >= 0 || !kept.attributes.empty() || !kept.decoded.empty())
      worth_a_layout_ = true;
    layout_.push_back(std::move(kept));
  }

  // The primitive's geometry from its Draco payload, and in `decoded` the TEXCOORD_n and
  // COLOR_n the extension names.
  Mesh draco_part(const tinygltf::Value& extension, std::vector<VertexAttribute>& decoded) const {
    if (!extension.IsObject() || !extension.Has("bufferView") ||
        !extension.Get("bufferView").IsInt())
      fail(std::string(kDracoExtension) + " without a bufferView");
    const int index = extension.Get("bufferView").GetNumberAsInt();
    if (index < 0 || index >= static_cast<int>(model_.bufferViews.size()))
      fail(std::string(kDracoExtension) + " bufferView " + std::to_string(index) + " out of range");
    const tinygltf::BufferView& view = model_.bufferViews[index];
    if (view.buffer < 0 || view.buffer >= static_cast<int>(model_.buffers.size()))
      fail(std::string(kDracoExtension) + " bufferView refers to a missing buffer");
    const std::vector<unsigned char>& buffer = model_.buffers[view.buffer].data;
    if (view.byteOffset > buffer.size() || view.byteLength > buffer.size() - view.byteOffset)
      fail(std::string(kDracoExtension) + " bufferView lies outside its buffer (file truncated?)");
    DracoAttributeIds ids;
    const tinygltf::Value& attributes = extension.Get("attributes");
    auto id_of = [&](const char* name) {
      return attributes.IsObject() && attributes.Has(name) && attributes.Get(name).IsInt()
                 ? attributes.Get(name).GetNumberAsInt()
                 : -1;
    };
    ids.position = id_of("POSITION");
    ids.normal = id_of("NORMAL");
    ids.color = id_of("COLOR_0");
    if (ids.position < 0) fail(std::string(kDracoExtension) + " has no POSITION attribute");
    if (attributes.IsObject())
      for (const std::string& name : attributes.Keys())
        if (name.rfind("TEXCOORD_", 0) == 0 || name.rfind("COLOR_", 0) == 0) {
          if (id_of(name.c_str()) < 0)
            fail(std::string(kDracoExtension) + " attribute " + name + " has no valid id");
          decoded.push_back({name, id_of(name.c_str()), 0, {}});
        }
    try {
      Mesh part = decode_draco(
          std::string_view(reinterpret_cast<const char*>(buffer.data()) + view.byteOffset,
                           view.byteLength),
          ids, &decoded);
      if (ids.color < 0) part.colors.resize(0, 3);
      return part;
    } catch (const InputError& e) {
      fail(e.what());
    }
  }

  const tinygltf::Model& model_;
  const std::vector<std::string>& images_;
  const char* what_;
  std::vector<LayoutPrimitive> layout_;
  bool worth_a_layout_ = false;
  std::vector<double> positions_, colors_;
  std::vector<int> triangles_;
  bool any_color_ = false;
  int primitives_seen_ = 0;
};

}  // namespace

AccessorView accessor_view(const tinygltf::Model& model, int index, const char* role,
                           const char* what) {
  if (index < 0 || index >= static_cast<int>(model.accessors.size()))
    fail(what, std::string(role) + " accessor " + std::to_string(index) + " out of range");
  const tinygltf::Accessor& accessor = model.accessors[index];
  const std::string name = std::string(role) + " accessor " + std::to_string(index);
  if (accessor.sparse.isSparse) fail(what, name + " is sparse, which is not supported");
  AccessorView view;
  view.count = accessor.count;
  view.component_type = accessor.componentType;
  view.normalized = accessor.normalized;
  view.components = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(accessor.type));
  const int component_size =
      tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(accessor.componentType));
  if (view.components <= 0 || component_size <= 0) fail(what, name + " has an invalid type");
  if (accessor.bufferView < 0 || accessor.bufferView >= static_cast<int>(model.bufferViews.size()))
    fail(what, name + " has no valid bufferView");
  const tinygltf::BufferView& buffer_view = model.bufferViews[accessor.bufferView];
  if (buffer_view.buffer < 0 || buffer_view.buffer >= static_cast<int>(model.buffers.size()))
    fail(what, name + ": its bufferView refers to a missing buffer");
  const std::vector<unsigned char>& buffer = model.buffers[buffer_view.buffer].data;
  const size_t element_size = static_cast<size_t>(view.components) * component_size;
  view.stride = buffer_view.byteStride ? buffer_view.byteStride : element_size;
  if (buffer_view.byteOffset > buffer.size() ||
      buffer_view.byteLength > buffer.size() - buffer_view.byteOffset)
    fail(what, name + ": bufferView lies outside its buffer (file truncated?)");
  const size_t offset = accessor.byteOffset;
  if (view.count > 0) {
    // Compared without overflow: count <= length keeps count * stride far below 2^64.
    const size_t length = buffer_view.byteLength;
    if (offset > length || view.count > length ||
        offset + (view.count - 1) * view.stride + element_size > length)
      fail(what, name + " needs more data than its bufferView holds (" +
                     std::to_string(view.count) + " elements, " + std::to_string(length) +
                     " bytes): file truncated?");
  }
  view.data = buffer.data() + buffer_view.byteOffset + offset;
  return view;
}

double accessor_component(const AccessorView& view, size_t element, int k) {
  const unsigned char* p = view.data + element * view.stride;
  switch (view.component_type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float value;
      std::memcpy(&value, p + 4 * k, 4);
      return value;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
      const double value = p[k];
      return view.normalized ? value / 255.0 : value;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t value;
      std::memcpy(&value, p + 2 * k, 2);
      return view.normalized ? value / 65535.0 : value;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t value;
      std::memcpy(&value, p + 4 * k, 4);
      return value;
    }
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      int8_t value;
      std::memcpy(&value, p + k, 1);
      return view.normalized ? std::max(value / 127.0, -1.0) : value;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t value;
      std::memcpy(&value, p + 2 * k, 2);
      return view.normalized ? std::max(value / 32767.0, -1.0) : value;
    }
  }
  return 0.0;
}

void load_gltf_model(std::string_view bytes, bool binary, const char* what, tinygltf::Model& model,
                     std::vector<std::string>& images) {
  if (bytes.size() > std::numeric_limits<unsigned int>::max())
    throw InputError(std::string(what) + ": file too large");
  tinygltf::TinyGLTF loader;
  ExternalFiles external;
  loader.SetFsCallbacks({refuse_file_exists, keep_path, refuse_read, refuse_write, &external});
  images.clear();
  loader.SetImageLoader(keep_image_bytes, &images);
  std::string error, warning;
  check_json_depth(binary ? split_glb(bytes).json : bytes, what);
  const std::string parsed = without_draco_indices(bytes, binary);
  const bool ok =
      binary ? loader.LoadBinaryFromMemory(&model, &error, &warning,
                                           reinterpret_cast<const unsigned char*>(parsed.data()),
                                           static_cast<unsigned int>(parsed.size()), "")
             : loader.LoadASCIIFromString(&model, &error, &warning, parsed.data(),
                                          static_cast<unsigned int>(parsed.size()), "");
  if (!ok) {
    if (!external.first.empty())
      throw InputError(std::string(what) + ": refers to the external file '" + external.first +
                       "'; uploads must be self-contained: embed buffers as data: URIs or use GLB");
    while (!error.empty() && (error.back() == '\n' || error.back() == ' ')) error.pop_back();
    throw InputError(std::string(what) + ": " + (error.empty() ? "cannot parse the file" : error));
  }
}

Mesh read_gltf(std::string_view bytes, bool binary) {
  const char* what = binary ? "GLB" : "glTF";
  tinygltf::Model model;
  std::vector<std::string> images;
  load_gltf_model(bytes, binary, what, model, images);
  return GltfReader(model, images, what).read();
}

}  // namespace lapmesh::io
