// Patching KHR_draco_mesh_compression primitives' JSON so that tinygltf parses them.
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
