#pragma once
// Writing meshes in any writable format.
#include <string>

#include "lapmesh/io/format.h"
#include "lapmesh/mesh.h"

namespace lapmesh {

struct WriteOptions {
  bool draco = false;      // GLB only: KHR_draco_mesh_compression
  int position_bits = 14;  // Draco position quantisation
};

// Serialises the mesh. Text formats write positions with %.17g so doubles round-trip.
// Throws ParameterError for a format that cannot be written.
std::string write_mesh(const Mesh& mesh, MeshFormat format, const WriteOptions& options = {});

// Writes bytes to a file (replacing it). Throws IoError when it cannot be opened or written.
void write_file_bytes(const std::string& path, const std::string& bytes);

// write_mesh to a file, format from the file name's extension. Throws IoError as above.
void write_mesh_file(const Mesh& mesh, const std::string& path, const WriteOptions& options = {});

}  // namespace lapmesh
