#include "lapmesh/io/format.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <string>

#include "io/formats_internal.h"
#include "lapmesh/error.h"

namespace lapmesh {
namespace {

std::string lower_extension(std::string_view file_name) {
  const size_t dot = file_name.rfind('.');
  if (dot == std::string_view::npos) return {};
  std::string ext(file_name.substr(dot + 1));
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool starts_with_word(std::string_view text, std::string_view word) {
  return text.size() >= word.size() && text.substr(0, word.size()) == word &&
         (text.size() == word.size() ||
          std::isspace(static_cast<unsigned char>(text[word.size()])));
}

std::string_view skip_space(std::string_view text) {
  size_t i = 0;
  while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  return text.substr(i);
}

}  // namespace

MeshFormat detect_format(std::string_view bytes, std::string_view file_name) {
  if (bytes.empty()) throw InputError("the file is empty");
  if (bytes.size() >= 4 && bytes.substr(0, 4) == "glTF") return MeshFormat::glb;
  if (bytes.size() >= 5 && bytes.substr(0, 5) == "DRACO") return MeshFormat::drc;
  if (bytes.size() >= 3 && bytes.substr(0, 3) == "ply" &&
      (bytes.size() == 3 || bytes[3] == '\n' || bytes[3] == '\r'))
    return MeshFormat::ply;
  std::string_view text = skip_space(bytes);
  if (starts_with_word(text, "OFF") || starts_with_word(text, "COFF") ||
      starts_with_word(text, "NOFF") || starts_with_word(text, "CNOFF"))
    return MeshFormat::off;
  if (!text.empty() && text[0] == '{' && text.find("\"asset\"") != std::string_view::npos)
    return MeshFormat::gltf;
  // Binary STL: an 80-byte header, a face count, and exactly 50 bytes per face.
  if (bytes.size() >= 84) {
    std::uint32_t count = 0;
    std::memcpy(&count, bytes.data() + 80, 4);
    if (84 + 50 * static_cast<std::uint64_t>(count) == bytes.size()) return MeshFormat::stl;
  }
  if (starts_with_word(text, "solid") &&
      (text.find("facet") != std::string_view::npos || lower_extension(file_name) == "stl"))
    return MeshFormat::stl;
  const std::string ext = lower_extension(file_name);
  if (ext == "stl") return MeshFormat::stl;
  // OBJ has no magic: accept text whose first statement is an OBJ keyword or a comment.
  static constexpr std::string_view kObjStarts[] = {"#", "v", "vn", "vt",     "f",
                                                    "o", "g", "s",  "mtllib", "usemtl"};
  for (std::string_view start : kObjStarts)
    if (starts_with_word(text, start) || (start == "#" && !text.empty() && text[0] == '#'))
      return MeshFormat::obj;
  if (ext == "obj") return MeshFormat::obj;
  throw InputError(
      "unrecognised mesh format: expected OBJ, OFF, PLY, STL, glTF, GLB or Draco content");
}

namespace io {

bool starts_as_obj(std::string_view start, std::uint64_t size, std::string_view file_name) {
  try {
    if (start.size() == size) return detect_format(start, file_name) == MeshFormat::obj;
    // What detect_format looks for past the start: binary STL's size, a glTF's "asset", an ASCII
    // STL's "facet".
    if (size >= 84 && start.size() >= 84) {
      std::uint32_t count = 0;
      std::memcpy(&count, start.data() + 80, 4);
      if (84 + 50 * static_cast<std::uint64_t>(count) == size) return false;
    }
    const std::string_view text = skip_space(start);
    if (text.empty() || text[0] == '{' || starts_with_word(text, "solid")) return false;
    return detect_format(start, file_name) == MeshFormat::obj;
  } catch (const InputError&) {
    return false;  // unrecognised: the whole file's read says so
  }
}

}  // namespace io

MeshFormat format_from_extension(std::string_view file_name) {
  const std::string ext = lower_extension(file_name);
  if (ext == "obj") return MeshFormat::obj;
  if (ext == "off") return MeshFormat::off;
  if (ext == "ply") return MeshFormat::ply;
  if (ext == "stl") return MeshFormat::stl;
  if (ext == "gltf") return MeshFormat::gltf;
  if (ext == "glb") return MeshFormat::glb;
  if (ext == "drc") return MeshFormat::drc;
  throw ParameterError("unknown mesh file extension '." + ext + "' in '" + std::string(file_name) +
                       "' (expected .obj, .off, .ply, .stl, .gltf, .glb or .drc)");
}

const char* extension(MeshFormat format) {
  switch (format) {
    case MeshFormat::obj:
      return "obj";
    case MeshFormat::off:
      return "off";
    case MeshFormat::ply:
      return "ply";
    case MeshFormat::stl:
      return "stl";
    case MeshFormat::gltf:
      return "gltf";
    case MeshFormat::glb:
      return "glb";
    case MeshFormat::drc:
      return "drc";
  }
  return "";
}

const char* to_string(MeshFormat format) {
  switch (format) {
    case MeshFormat::obj:
      return "OBJ";
    case MeshFormat::off:
      return "OFF";
    case MeshFormat::ply:
      return "PLY";
    case MeshFormat::stl:
      return "STL";
    case MeshFormat::gltf:
      return "glTF";
    case MeshFormat::glb:
      return "GLB";
    case MeshFormat::drc:
      return "Draco";
  }
  return "unknown";
}

}  // namespace lapmesh
