#pragma once
// One reader and writer per format; read_mesh.cpp and write_mesh.cpp dispatch to them.
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "lapmesh/io/layout.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/mesh.h"

namespace lapmesh::io {

// A file's bytes as read_mesh_file parses them: a regular file's in uncleared memory on huge
// pages (platform/memory.h), anything else's (a pipe) as read_file_bytes reads them.
struct FileBuffer {
  struct Free {
    void operator()(char* data) const { std::free(data); }
  };
  std::unique_ptr<char, Free> held;
  std::size_t size = 0;
  std::string streamed;
  std::string_view bytes() const { return held ? std::string_view(held.get(), size) : streamed; }
};
// Throws InputError as read_file_bytes does.
FileBuffer read_file_buffer(const std::string& path);

// Whether detect_format of a whole file of `size` bytes that begins with `start` says OBJ: false
// also when the start cannot tell (a format recognised by what comes later, or all spaces).
bool starts_as_obj(std::string_view start, std::uint64_t size, std::string_view file_name);
// One huge page (platform/memory.h): read_obj_file's buffer per thread, whose bytes are still in
// the core's cache when they are parsed.
inline constexpr std::size_t kObjFileWindow = std::size_t{2} << 20;
// chunks: how many runs of lines are parsed in parallel (0: one per thread for a large file);
// the result is the same for any count.
Mesh read_obj(std::string_view bytes, int chunks = 0);
// read_obj of a regular file's `size` bytes, read from `fd` by each chunk's thread through a
// buffer of `window` bytes (grown for a longer line) rather than into memory of the file's size:
// the same mesh, bit for bit. Nothing when a chunk has a problem (which read_obj of the whole
// file reports by its line) or the file cannot be read to `size` bytes.
std::optional<Mesh> read_obj_file(int fd, std::size_t size, int chunks = 0,
                                  std::size_t window = kObjFileWindow);
// The triangles read_obj makes of the f lines, counted without parsing them: corners - 2 per line
// (a polygon is fan-triangulated), 0 for a line of fewer than 3 corners (which read_obj refuses).
std::uint64_t obj_declared_triangles(std::string_view bytes);
// With the mesh's layout (lapmesh/io/layout.h): an OBJ's vt, or a glTF's TEXCOORD_0, per corner.
std::string write_obj(const Mesh& mesh);
// A glTF layout (SourceLayout::glb) as an OBJ's: TEXCOORD_0 of every layout vertex as vt, v
// flipped (glTF's texture origin is its top-left corner, OBJ's its bottom-left), the layout's
// triangles as corners and each corner's vt (-1 in a primitive without TEXCOORD_0). No vt (0
// rows) when the layout has none or its primitives do not cover its vertices.
SourceLayout gltf_layout_as_obj(const SourceLayout& layout);

Mesh read_off(std::string_view bytes);
// The face count of an OFF header; throws InputError where read_off would.
std::uint64_t off_declared_faces(std::string_view bytes);
std::string write_off(const Mesh& mesh);

// ASCII or binary of either byte order; written binary little-endian with double coordinates.
Mesh read_ply(std::string_view bytes);
// The count of the header's "face" element (0 without one); throws InputError where read_ply would.
std::uint64_t ply_declared_faces(std::string_view bytes);
std::string write_ply(const Mesh& mesh);

// ASCII or binary; every corner read as a vertex of its own (cleaning welds). Written binary.
Mesh read_stl(std::string_view bytes);
std::string write_stl(const Mesh& mesh);

// glTF 2.0 as JSON (binary = false; buffers must be embedded as data: URIs) or GLB.
Mesh read_gltf(std::string_view bytes, bool binary);
std::string write_glb(const Mesh& mesh, const WriteOptions& options);

// Draco attribute unique ids (glTF's KHR_draco_mesh_compression maps names to them); -1 means
// "absent" when writing and "the first attribute of that kind" when reading.
struct DracoAttributeIds {
  int position = -1;
  int normal = -1;
  int color = -1;
};
// A glTF attribute besides position and normal (TEXCOORD_n, COLOR_n): its glTF name, its Draco
// unique id (in a Draco payload; -1 elsewhere), `components` float values per vertex.
struct VertexAttribute {
  std::string name;
  int id = -1;
  int components = 0;
  std::vector<float> values;
};
// Draco's quantisation of texture coordinates: a decoded coordinate is within half of
// 1 / (2^bits - 1) of the largest extent of its primitive's coordinates (both axes share one
// step).
inline constexpr int kDracoTexcoordBits = 12;
// Encodes positions, the given normals (if n rows), colours (if present) and `attributes` (their
// ids are set), keeping vertex and face order. Throws ParameterError for bad quantisation.
std::string encode_draco(const Mesh& mesh, const Eigen::MatrixX3d& normals, int position_bits,
                         DracoAttributeIds* ids,
                         std::vector<VertexAttribute>* attributes = nullptr);
// Decodes a Draco mesh; `attributes` (by name and id) get their components and values. Throws
// InputError for bytes it cannot decode or an attribute id it does not hold.
Mesh decode_draco(std::string_view bytes, const DracoAttributeIds& ids = {},
                  std::vector<VertexAttribute>* attributes = nullptr);

}  // namespace lapmesh::io
