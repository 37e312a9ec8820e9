// glTF 2.0 (JSON and GLB) through tinygltf; KHR_draco_mesh_compression through Draco.
#include <tiny_gltf.h>

#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "io/formats_internal.h"
#include "lapmesh/error.h"
#include "lapmesh/normals.h"

namespace lapmesh::io {
namespace {

constexpr const char* kDracoExtension = "KHR_draco_mesh_compression";

// ---------------------------------------------------------------------------------------------
// Reading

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
// Images are irrelevant to the geometry: skip decoding them.
bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                const unsigned char*, int, void*) {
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

// The JSON text of a glTF file: all of it, or a GLB's JSON chunk (as far as the header's length
// lies within the bytes; tinygltf judges the header).
std::string_view json_text(std::string_view bytes, bool binary) {
  if (!binary) return bytes;
  if (bytes.size() < 20) return {};
  uint32_t json_length = 0;
  std::memcpy(&json_length, bytes.data() + 12, 4);
  return bytes.substr(20, json_length);
}

// tinygltf 2.7 rejects an indices accessor without a bufferView, which is exactly how
// KHR_draco_mesh_compression primitives are written (the indices come from the Draco payload).
// Such primitives are decoded from the payload alone, so their "indices" are dropped before
// tinygltf parses the JSON. Returns the bytes to parse: the input itself when nothing changes.
std::string without_draco_indices(std::string_view bytes, bool binary) {
  std::string_view json = bytes;
  uint32_t json_length = 0;
  if (binary) {
    if (bytes.size() < 20) return std::string(bytes);
    std::memcpy(&json_length, bytes.data() + 12, 4);
    if (json_length > bytes.size() - 20) return std::string(bytes);
    json = bytes.substr(20, json_length);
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
  std::string patched = document.dump();
  if (!binary) return patched;
  patched.resize((patched.size() + 3) / 4 * 4, ' ');
  std::string out(bytes.substr(0, 12));
  const uint32_t chunk_length = static_cast<uint32_t>(patched.size());
  out.append(reinterpret_cast<const char*>(&chunk_length), 4);
  out.append(bytes.substr(16, 4));  // chunk type "JSON"
  out += patched;
  const size_t rest = 20 + ((static_cast<size_t>(json_length) + 3) / 4 * 4);
  if (rest < bytes.size()) out.append(bytes.substr(rest));
  const uint32_t total = static_cast<uint32_t>(out.size());
  std::memcpy(out.data() + 8, &total, 4);
  return out;
}

class GltfReader {
 public:
  GltfReader(const tinygltf::Model& model, const char* what) : model_(model), what_(what) {}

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

  // The bytes and layout behind an accessor, checked to lie inside its buffer.
  struct View {
    const unsigned char* data = nullptr;
    size_t stride = 0;
    size_t count = 0;
    int components = 0;
    int component_type = 0;
    bool normalized = false;
  };

  View accessor_view(int index, const char* role) const {
    if (index < 0 || index >= static_cast<int>(model_.accessors.size()))
      fail(std::string(role) + " accessor " + std::to_string(index) + " out of range");
    const tinygltf::Accessor& accessor = model_.accessors[index];
    const std::string name = std::string(role) + " accessor " + std::to_string(index);
    if (accessor.sparse.isSparse) fail(name + " is sparse, which is not supported");
    View view;
    view.count = accessor.count;
    view.component_type = accessor.componentType;
    view.normalized = accessor.normalized;
    view.components = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(accessor.type));
    const int component_size =
        tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(accessor.componentType));
    if (view.components <= 0 || component_size <= 0) fail(name + " has an invalid type");
    if (accessor.bufferView < 0 ||
        accessor.bufferView >= static_cast<int>(model_.bufferViews.size()))
      fail(name + " has no valid bufferView");
    const tinygltf::BufferView& buffer_view = model_.bufferViews[accessor.bufferView];
    if (buffer_view.buffer < 0 || buffer_view.buffer >= static_cast<int>(model_.buffers.size()))
      fail(name + ": its bufferView refers to a missing buffer");
    const std::vector<unsigned char>& buffer = model_.buffers[buffer_view.buffer].data;
    const size_t element_size = static_cast<size_t>(view.components) * component_size;
    view.stride = buffer_view.byteStride ? buffer_view.byteStride : element_size;
    if (buffer_view.byteOffset > buffer.size() ||
        buffer_view.byteLength > buffer.size() - buffer_view.byteOffset)
      fail(name + ": bufferView lies outside its buffer (file truncated?)");
    const size_t offset = accessor.byteOffset;
    if (view.count > 0) {
      // Compared without overflow: count <= length keeps count * stride far below 2^64.
      const size_t length = buffer_view.byteLength;
      if (offset > length || view.count > length ||
          offset + (view.count - 1) * view.stride + element_size > length)
        fail(name + " needs more data than its bufferView holds (" + std::to_string(view.count) +
             " elements, " + std::to_string(length) + " bytes): file truncated?");
    }
    view.data = buffer.data() + buffer_view.byteOffset + offset;
    return view;
  }

  static double component(const View& view, size_t element, int k) {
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

  void add_primitive(const tinygltf::Primitive& primitive, const Eigen::Matrix4d& transform) {
    ++primitives_seen_;
    const int mode = primitive.mode < 0 ? TINYGLTF_MODE_TRIANGLES : primitive.mode;
    if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
        mode != TINYGLTF_MODE_TRIANGLE_FAN)
      return;  // points and lines carry no surface

    Mesh part;
    std::vector<uint64_t> indices;
    auto draco = primitive.extensions.find(kDracoExtension);
    if (draco != primitive.extensions.end()) {
      part = draco_part(draco->second);
      indices.reserve(static_cast<size_t>(part.triangles.size()));
      for (int f = 0; f < part.face_count(); ++f)
        for (int k = 0; k < 3; ++k) indices.push_back(static_cast<uint64_t>(part.triangles(f, k)));
    } else {
      auto position = primitive.attributes.find("POSITION");
      if (position == primitive.attributes.end()) fail("a primitive has no POSITION attribute");
      const View positions = accessor_view(position->second, "POSITION");
      if (positions.components != 3 || positions.component_type != TINYGLTF_COMPONENT_TYPE_FLOAT)
        fail("POSITION must be float VEC3");
      part.positions.resize(static_cast<Eigen::Index>(positions.count), 3);
      for (size_t v = 0; v < positions.count; ++v)
        for (int k = 0; k < 3; ++k)
          part.positions(static_cast<Eigen::Index>(v), k) = component(positions, v, k);
      auto color = primitive.attributes.find("COLOR_0");
      if (color != primitive.attributes.end()) {
        const View colors = accessor_view(color->second, "COLOR_0");
        if (colors.components < 3 || colors.count != positions.count)
          fail("COLOR_0 must be VEC3 or VEC4 with one entry per vertex");
        part.colors.resize(part.positions.rows(), 3);
        for (size_t v = 0; v < colors.count; ++v)
          for (int k = 0; k < 3; ++k)
            part.colors(static_cast<Eigen::Index>(v), k) = component(colors, v, k);
      }
      if (primitive.indices >= 0) {
        const View view = accessor_view(primitive.indices, "indices");
        if (view.components != 1 ||
            (view.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
             view.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
             view.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
          fail("indices must be unsigned byte, short or int scalars");
        indices.resize(view.count);
        for (size_t i = 0; i < view.count; ++i)
          indices[i] = static_cast<uint64_t>(component(
              View{view.data, view.stride, view.count, 1, view.component_type, false}, i, 0));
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

    const int base = static_cast<int>(positions_.size() / 3);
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

    // A mirroring transform turns counter-clockwise faces clockwise: swap two corners back.
    const bool mirrored = transform.topLeftCorner<3, 3>().determinant() < 0;
    auto add_triangle = [&](uint64_t a, uint64_t b, uint64_t c) {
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
  }

  Mesh draco_part(const tinygltf::Value& extension) const {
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
    try {
      Mesh part = decode_draco(
          std::string_view(reinterpret_cast<const char*>(buffer.data()) + view.byteOffset,
                           view.byteLength),
          ids);
      if (ids.color < 0) part.colors.resize(0, 3);
      return part;
    } catch (const InputError& e) {
      fail(e.what());
    }
  }

  const tinygltf::Model& model_;
  const char* what_;
  std::vector<double> positions_, colors_;
  std::vector<int> triangles_;
  bool any_color_ = false;
  int primitives_seen_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Writing

class GlbBuilder {
 public:
  GlbBuilder() {
    model_.asset.version = "2.0";
    model_.asset.generator = "lapmesh";
    model_.buffers.emplace_back();
  }

  // Appends bytes as a new bufferView (4-byte aligned, as accessors require); returns its index.
  int add_view(const void* data, size_t size, int target) {
    std::vector<unsigned char>& bytes = model_.buffers[0].data;
    bytes.resize((bytes.size() + 3) / 4 * 4, 0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = bytes.size();
    view.byteLength = size;
    view.target = target;
    const auto* begin = static_cast<const unsigned char*>(data);
    bytes.insert(bytes.end(), begin, begin + size);
    model_.bufferViews.push_back(view);
    return static_cast<int>(model_.bufferViews.size() - 1);
  }

  int add_accessor(int view, int component_type, int type, size_t count,
                   std::vector<double> min = {}, std::vector<double> max = {}) {
    tinygltf::Accessor accessor;
    accessor.bufferView = view;
    accessor.componentType = component_type;
    accessor.type = type;
    accessor.count = count;
    accessor.minValues = std::move(min);
    accessor.maxValues = std::move(max);
    model_.accessors.push_back(accessor);
    return static_cast<int>(model_.accessors.size() - 1);
  }

  std::string finish(tinygltf::Primitive primitive) {
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    tinygltf::Mesh mesh;
    mesh.primitives.push_back(std::move(primitive));
    model_.meshes.push_back(std::move(mesh));
    tinygltf::Node node;
    node.mesh = 0;
    model_.nodes.push_back(node);
    tinygltf::Scene scene;
    scene.nodes.push_back(0);
    model_.scenes.push_back(scene);
    model_.defaultScene = 0;
    model_.buffers[0].data.resize((model_.buffers[0].data.size() + 3) / 4 * 4, 0);
    std::ostringstream out;
    tinygltf::TinyGLTF writer;
    if (!writer.WriteGltfSceneToStream(&model_, out, false, true))
      throw ParameterError("GLB: writing failed");
    return std::move(out).str();
  }

  tinygltf::Model& model() { return model_; }

 private:
  tinygltf::Model model_;
};

std::vector<float> to_float(const Eigen::MatrixX3d& values) {
  std::vector<float> out(static_cast<size_t>(values.size()));
  for (Eigen::Index v = 0; v < values.rows(); ++v)
    for (int k = 0; k < 3; ++k)
      out[static_cast<size_t>(v) * 3 + k] = static_cast<float>(values(v, k));
  return out;
}

// The mesh's own normals where they are usable unit vectors, computed ones elsewhere; rounded
// to float32 and renormalised so that viewers and the validator see unit length.
Eigen::MatrixX3d normals_to_write(const Mesh& mesh) {
  Eigen::MatrixX3d normals = vertex_normals(mesh.positions, mesh.triangles);
  if (mesh.normals.rows() == mesh.vertex_count())
    for (int v = 0; v < mesh.vertex_count(); ++v) {
      const double length = mesh.normals.row(v).norm();
      if (std::isfinite(length) && length > 1e-12) normals.row(v) = mesh.normals.row(v) / length;
    }
  return normals;
}

}  // namespace

Mesh read_gltf(std::string_view bytes, bool binary) {
  const char* what = binary ? "GLB" : "glTF";
  if (bytes.size() > std::numeric_limits<unsigned int>::max())
    throw InputError(std::string(what) + ": file too large");
  tinygltf::TinyGLTF loader;
  ExternalFiles external;
  loader.SetFsCallbacks({refuse_file_exists, keep_path, refuse_read, refuse_write, &external});
  loader.SetImageLoader(skip_image, nullptr);
  tinygltf::Model model;
  std::string error, warning;
  check_json_depth(json_text(bytes, binary), what);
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
  return GltfReader(model, what).read();
}

std::string write_glb(const Mesh& mesh, const WriteOptions& options) {
  if (mesh.vertex_count() == 0 || mesh.face_count() == 0)
    throw ParameterError("GLB: cannot write a mesh without vertices or faces");
  for (Eigen::Index v = 0; v < mesh.positions.rows(); ++v)
    for (int k = 0; k < 3; ++k)
      if (!(std::abs(mesh.positions(v, k)) <= FLT_MAX))
        throw ParameterError("GLB: vertex " + std::to_string(v) + " has coordinate " +
                             std::to_string(mesh.positions(v, k)) + " outside float32's range");
  const Eigen::MatrixX3d normals = normals_to_write(mesh);
  const bool colored = mesh.colors.rows() == mesh.vertex_count();
  Eigen::MatrixX3d colors;
  if (colored) colors = mesh.colors.cwiseMax(0.0).cwiseMin(1.0);

  GlbBuilder glb;
  const size_t n = static_cast<size_t>(mesh.vertex_count());
  const std::vector<float> positions = to_float(mesh.positions);
  std::vector<double> min(3, std::numeric_limits<double>::infinity());
  std::vector<double> max(3, -std::numeric_limits<double>::infinity());
  tinygltf::Primitive primitive;

  if (options.draco) {
    DracoAttributeIds ids;
    Mesh quantised_source = mesh;
    quantised_source.colors = colors;
    const std::string payload =
        encode_draco(quantised_source, normals, options.position_bits, &ids);
    // min/max must describe the decoded (quantised) positions.
    const Mesh decoded = decode_draco(payload, ids);
    for (Eigen::Index v = 0; v < decoded.positions.rows(); ++v)
      for (int k = 0; k < 3; ++k) {
        const double value = static_cast<float>(decoded.positions(v, k));
        min[k] = std::min(min[k], value);
        max[k] = std::max(max[k], value);
      }
    const int view = glb.add_view(payload.data(), payload.size(), 0);
    const size_t points = static_cast<size_t>(decoded.positions.rows());
    tinygltf::Value::Object attribute_ids;
    primitive.attributes["POSITION"] =
        glb.add_accessor(-1, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, points, min, max);
    attribute_ids["POSITION"] = tinygltf::Value(ids.position);
    primitive.attributes["NORMAL"] =
        glb.add_accessor(-1, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, points);
    attribute_ids["NORMAL"] = tinygltf::Value(ids.normal);
    if (colored) {
      primitive.attributes["COLOR_0"] =
          glb.add_accessor(-1, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, points);
      attribute_ids["COLOR_0"] = tinygltf::Value(ids.color);
    }
    primitive.indices =
        glb.add_accessor(-1, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                         static_cast<size_t>(decoded.triangles.size()));
    tinygltf::Value::Object extension;
    extension["bufferView"] = tinygltf::Value(view);
    extension["attributes"] = tinygltf::Value(attribute_ids);
    primitive.extensions[kDracoExtension] = tinygltf::Value(extension);
    glb.model().extensionsUsed.push_back(kDracoExtension);
    glb.model().extensionsRequired.push_back(kDracoExtension);
    return glb.finish(std::move(primitive));
  }

  for (size_t v = 0; v < n; ++v)
    for (int k = 0; k < 3; ++k) {
      min[k] = std::min(min[k], static_cast<double>(positions[v * 3 + k]));
      max[k] = std::max(max[k], static_cast<double>(positions[v * 3 + k]));
    }
  const std::vector<float> normal_values = to_float(normals);
  std::vector<uint32_t> indices(static_cast<size_t>(mesh.triangles.size()));
  for (int f = 0; f < mesh.face_count(); ++f)
    for (int k = 0; k < 3; ++k)
      indices[static_cast<size_t>(f) * 3 + k] = static_cast<uint32_t>(mesh.triangles(f, k));
  primitive.attributes["POSITION"] = glb.add_accessor(
      glb.add_view(positions.data(), positions.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
      TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n, min, max);
  primitive.attributes["NORMAL"] = glb.add_accessor(
      glb.add_view(normal_values.data(), normal_values.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
      TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n);
  if (colored) {
    const std::vector<float> color_values = to_float(colors);
    primitive.attributes["COLOR_0"] = glb.add_accessor(
        glb.add_view(color_values.data(), color_values.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
        TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n);
  }
  primitive.indices = glb.add_accessor(
      glb.add_view(indices.data(), indices.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
      TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size());
  return glb.finish(std::move(primitive));
}

}  // namespace lapmesh::io
