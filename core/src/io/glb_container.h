#pragma once
// The GLB container (glTF 2.0 §4.4): a 12-byte header, a JSON chunk, then optional chunks (the
// BIN buffer). The only place that knows the header and chunk arithmetic.
#include <cstdint>
#include <string>
#include <string_view>

namespace lapmesh::io {

struct GlbChunks {
  std::string_view json;  // the JSON chunk's text, as far as its length lies within the bytes
  std::string_view rest;  // every byte after the JSON chunk (padded to 4), chunk headers included
  bool complete = false;  // the header and the JSON chunk's length lie within the bytes
};

// Splits GLB bytes; never throws (tinygltf judges a malformed header and reports it).
GlbChunks split_glb(std::string_view bytes);

// GLB bytes with the JSON chunk replaced by json (padded with spaces) and the rest kept.
std::string join_glb(std::string_view original, std::string_view json, std::string_view rest);

}  // namespace lapmesh::io
