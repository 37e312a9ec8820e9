#pragma once
// Helpers shared by the I/O tests: error capture, sample meshes, hand-built binary files.
#include <cstdint>
#include <cstring>
#include <string>

#include "lapmesh/error.h"
#include "lapmesh/io/read_mesh.h"
#include "support.h"

namespace lapmesh::test {

// The InputError message read_mesh gives for these bytes, or "no error".
inline std::string read_error(std::string_view bytes, std::string_view name = {}) {
  try {
    read_mesh(bytes, name);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

inline bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// A small real mesh with smooth per-vertex colours derived from the positions.
inline Mesh colored_sample() {
  Mesh mesh = read_mesh_file(test_mesh("spot_low_resolution.obj"));
  const Eigen::RowVector3d lo = mesh.positions.colwise().minCoeff();
  const Eigen::RowVector3d span = mesh.positions.colwise().maxCoeff() - lo;
  mesh.colors.resize(mesh.vertex_count(), 3);
  for (int v = 0; v < mesh.vertex_count(); ++v)
    mesh.colors.row(v) = (mesh.positions.row(v) - lo).cwiseQuotient(span);
  return mesh;
}

template <typename T>
void append_pod(std::string& out, T value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof value);
}

// A GLB file from a JSON document and a binary chunk (both padded to 4 bytes here).
inline std::string make_glb(std::string json, std::string bin) {
  json.resize((json.size() + 3) / 4 * 4, ' ');
  bin.resize((bin.size() + 3) / 4 * 4, '\0');
  std::string out = "glTF";
  append_pod<uint32_t>(out, 2);
  append_pod<uint32_t>(
      out, static_cast<uint32_t>(12 + 8 + json.size() + (bin.empty() ? 0 : 8 + bin.size())));
  append_pod<uint32_t>(out, static_cast<uint32_t>(json.size()));
  out += "JSON" + json;
  if (!bin.empty()) {
    append_pod<uint32_t>(out, static_cast<uint32_t>(bin.size()));
    out += std::string("BIN\0", 4) + bin;
  }
  return out;
}

inline std::string base64(const std::string& bytes) {
  static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t group = static_cast<uint8_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) group |= static_cast<uint8_t>(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) group |= static_cast<uint8_t>(bytes[i + 2]);
    out += digits[(group >> 18) & 63];
    out += digits[(group >> 12) & 63];
    out += i + 1 < bytes.size() ? digits[(group >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? digits[group & 63] : '=';
  }
  return out;
}

// Raw little-endian floats, for hand-built binary buffers.
inline std::string floats(std::initializer_list<float> values) {
  std::string out;
  for (float v : values) append_pod(out, v);
  return out;
}

// Runs the glTF-Validator script on files; returns its exit status and output.
inline CommandResult validate_gltf(const std::string& files) {
  return run_command("node " + source_dir() + "/tests/tools/validate_gltf.mjs " + files);
}

}  // namespace lapmesh::test
