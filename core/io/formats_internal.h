#pragma once
// One reader and writer per format; read_mesh.cpp and write_mesh.cpp dispatch to them.
#include <string>
#include <string_view>

#include "core/mesh.h"

namespace lapmesh::io {

Mesh read_obj(std::string_view bytes);
std::string write_obj(const Mesh& mesh);

}  // namespace lapmesh::io
