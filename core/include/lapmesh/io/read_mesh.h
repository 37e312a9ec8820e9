#pragma once
// Reading meshes from bytes in any supported format.
#include <string>
#include <string_view>

#include "lapmesh/io/format.h"
#include "lapmesh/mesh.h"

namespace lapmesh {

// Parses a mesh in any supported format (detected from content). Polygons are triangulated.
// The result is validated (finite coordinates, every index in range, at least one face) but not
// cleaned: see clean.h. Throws InputError with a message naming the problem and, for text
// formats, the line.
Mesh read_mesh(std::string_view bytes, std::string_view file_name = {});

// read_mesh on a file's contents; a missing or unreadable file is an InputError too.
Mesh read_mesh_file(const std::string& path);

// Reads a whole file; throws InputError when it cannot be opened.
std::string read_file_bytes(const std::string& path);

}  // namespace lapmesh
