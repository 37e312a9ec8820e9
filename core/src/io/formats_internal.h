#pragma once
// One reader and writer per format; read_mesh.cpp and write_mesh.cpp dispatch to them.
#include <cstdint>
#include <string>
#include <string_view>

#include "lapmesh/io/write_mesh.h"
#include "lapmesh/mesh.h"

namespace lapmesh::io {

// chunks: how many runs of lines are parsed in parallel (0: one per thread for a large file);
// the result is the same for any count.
Mesh read_obj(std::string_view bytes, int chunks = 0);
std::string write_obj(const Mesh& mesh);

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
// Encodes positions, the given normals (if n rows) and colours (if present), keeping vertex and
// face order. Throws ParameterError for bad quantisation.
std::string encode_draco(const Mesh& mesh, const Eigen::MatrixX3d& normals, int position_bits,
                         DracoAttributeIds* ids);
Mesh decode_draco(std::string_view bytes, const DracoAttributeIds& ids = {});

}  // namespace lapmesh::io
