// What a file declares about its size, read without parsing it (lapmesh/io/format.h).
#include <cstring>

#include "io/formats_internal.h"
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

// The face lines of an OBJ ("f ..."), counted without parsing: each is one face or more.
std::uint64_t obj_face_lines(std::string_view bytes) {
  std::uint64_t faces = 0;
  for (std::size_t at = 0; at < bytes.size();) {
    while (at < bytes.size() && (bytes[at] == ' ' || bytes[at] == '\t')) ++at;
    if (at + 1 < bytes.size() && bytes[at] == 'f' &&
        (bytes[at + 1] == ' ' || bytes[at + 1] == '\t'))
      ++faces;
    const void* end = std::memchr(bytes.data() + at, '\n', bytes.size() - at);
    if (!end) break;
    at = static_cast<std::size_t>(static_cast<const char*>(end) - bytes.data()) + 1;
  }
  return faces;
}

}  // namespace

std::optional<std::uint64_t> declared_face_count(std::string_view bytes, MeshFormat format) {
  try {
    switch (format) {
      case MeshFormat::stl:
        return stl_declared_triangles(bytes);
      case MeshFormat::obj:
        return obj_face_lines(bytes);
      case MeshFormat::off:
        return io::off_declared_faces(bytes);
      case MeshFormat::ply:
        return io::ply_declared_faces(bytes);
      case MeshFormat::gltf:
      case MeshFormat::glb:
      case MeshFormat::drc:
        return std::nullopt;
    }
  } catch (const InputError&) {
    // A malformed header: the reader reports it, with its line.
  }
  return std::nullopt;
}

}  // namespace lapmesh
