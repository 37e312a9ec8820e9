// What a file declares about its size, read without parsing it (lapmesh/io/format.h).
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <vector>

#include "io/formats_internal.h"
#include "io/glb_container.h"
#include "lapmesh/error.h"
#include "lapmesh/io/format.h"

namespace lapmesh {
namespace {

// A binary STL's header count, when the file's size agrees with it (84 bytes of header and
// count, 50 per triangle); nullopt for anything else (ASCII STL, a count that lies).
std::optional<std::uint64_t> stl_declared_triangles(std::string_view bytes) {
  if (bytes.size() < 84) return std::nullopt;
  std::uint32_t count = 0;
  std::memcpy(&count, bytes.data() + 80, sizeof count);
  if (84 + 50 * std::uint64_t{count} != bytes.size()) return std::nullopt;
  return count;
}

std::uint64_t saturating_add(std::uint64_t a, std::uint64_t b) {
  return a > std::numeric_limits<std::uint64_t>::max() - b
             ? std::numeric_limits<std::uint64_t>::max()
             : a + b;
}

struct GltfCounts {
  std::uint64_t triangles = 0;
  std::uint64_t vertices = 0;
};

// The triangles and vertices of a glTF's default scene once flattened as the reader flattens it
// (every node that names a mesh adds a copy of that mesh), from the JSON alone. Instancing makes
// a small file declare a huge mesh: ten thousand nodes naming one mesh of 10^5 vertices are 10^9
// vertices. nullopt where the JSON is unreadable; references out of range count nothing (the
// reader reports them).
std::optional<GltfCounts> gltf_flattened_counts(std::string_view json_text) {
  using nlohmann::json;
  const json gltf = json::parse(json_text.begin(), json_text.end(), nullptr, false);
  if (gltf.is_discarded() || !gltf.is_object()) return std::nullopt;
  const auto array = [&gltf](const char* key) -> const json& {
    static const json empty = json::array();
    const auto it = gltf.find(key);
    return it != gltf.end() && it->is_array() ? *it : empty;
  };
  const json& accessors = array("accessors");
  const json& meshes = array("meshes");
  const json& nodes = array("nodes");
  const json& scenes = array("scenes");
  const auto accessor_count = [&accessors](const json& index) -> std::uint64_t {
    if (!index.is_number_unsigned() || index.get<std::uint64_t>() >= accessors.size()) return 0;
    const json& accessor = accessors[index.get<std::size_t>()];
    const auto count = accessor.is_object() ? accessor.find("count") : accessor.end();
    return count != accessor.end() && count->is_number_unsigned() ? count->get<std::uint64_t>() : 0;
  };
  std::vector<GltfCounts> per_mesh(meshes.size());
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const auto primitives = meshes[m].is_object() ? meshes[m].find("primitives") : meshes[m].end();
    if (primitives == meshes[m].end() || !primitives->is_array()) continue;
    for (const json& primitive : *primitives) {
      if (!primitive.is_object()) continue;
      const auto mode_field = primitive.find("mode");
      const std::uint64_t mode = mode_field != primitive.end() && mode_field->is_number_unsigned()
                                     ? mode_field->get<std::uint64_t>()
                                     : 4;
      if (mode < 4 || mode > 6) continue;  // points and lines: no surface
      const auto attributes = primitive.find("attributes");
      const std::uint64_t vertices = attributes != primitive.end() && attributes->is_object() &&
                                             attributes->contains("POSITION")
                                         ? accessor_count((*attributes)["POSITION"])
                                         : 0;
      const auto indices = primitive.find("indices");
      const std::uint64_t corners =
          indices != primitive.end() ? accessor_count(*indices) : vertices;
      const std::uint64_t triangles = mode == 4 ? corners / 3 : (corners >= 3 ? corners - 2 : 0);
      per_mesh[m].triangles = saturating_add(per_mesh[m].triangles, triangles);
      per_mesh[m].vertices = saturating_add(per_mesh[m].vertices, vertices);
    }
  }
  GltfCounts total;
  const auto add_mesh = [&](const json& index) {
    if (!index.is_number_unsigned() || index.get<std::uint64_t>() >= per_mesh.size()) return;
    const GltfCounts& counts = per_mesh[index.get<std::size_t>()];
    total.triangles = saturating_add(total.triangles, counts.triangles);
    total.vertices = saturating_add(total.vertices, counts.vertices);
  };
  if (scenes.empty()) {
    for (std::size_t m = 0; m < meshes.size(); ++m) add_mesh(json(m));
    return total;
  }
  const auto scene_field = gltf.find("scene");
  const std::uint64_t scene = scene_field != gltf.end() && scene_field->is_number_unsigned()
                                  ? scene_field->get<std::uint64_t>()
                                  : 0;
  if (scene >= scenes.size() || !scenes[scene].is_object()) return total;
  const auto roots = scenes[scene].find("nodes");
  if (roots == scenes[scene].end() || !roots->is_array()) return total;
  // An explicit stack, each node visited once (a second visit is a cycle the reader refuses).
  std::vector<char> visited(nodes.size(), 0);
  std::vector<std::uint64_t> stack;
  for (const json& root : *roots)
    if (root.is_number_unsigned()) stack.push_back(root.get<std::uint64_t>());
  while (!stack.empty()) {
    const std::uint64_t index = stack.back();
    stack.pop_back();
    if (index >= nodes.size() || visited[index] || !nodes[index].is_object()) continue;
    visited[index] = 1;
    const json& node = nodes[index];
    if (const auto mesh = node.find("mesh"); mesh != node.end()) add_mesh(*mesh);
    if (const auto children = node.find("children"); children != node.end() && children->is_array())
      for (const json& child : *children)
        if (child.is_number_unsigned()) stack.push_back(child.get<std::uint64_t>());
  }
  return total;
}

std::optional<GltfCounts> gltf_counts(std::string_view bytes, MeshFormat format) {
  if (format == MeshFormat::gltf) return gltf_flattened_counts(bytes);
  if (format == MeshFormat::glb) {
    const io::GlbChunks chunks = io::split_glb(bytes);
    if (chunks.complete) return gltf_flattened_counts(chunks.json);
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::uint64_t> declared_vertex_count(std::string_view bytes, MeshFormat format) {
  const auto counts = gltf_counts(bytes, format);
  return counts ? std::optional<std::uint64_t>(counts->vertices) : std::nullopt;
}

std::optional<std::uint64_t> declared_face_count(std::string_view bytes, MeshFormat format) {
  try {
    switch (format) {
      case MeshFormat::stl:
        return stl_declared_triangles(bytes);
      case MeshFormat::obj:
        return io::obj_declared_triangles(bytes);
      case MeshFormat::off:
        return io::off_declared_faces(bytes);
      case MeshFormat::ply:
        return io::ply_declared_faces(bytes);
      case MeshFormat::gltf:
      case MeshFormat::glb:
        if (const auto counts = gltf_counts(bytes, format)) return counts->triangles;
        return std::nullopt;
      case MeshFormat::drc:
        return std::nullopt;
    }
  } catch (const InputError&) {
    // A malformed header: the reader reports it, with its line.
  }
  return std::nullopt;
}

}  // namespace lapmesh
