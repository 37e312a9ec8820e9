#pragma once
// A content hash of a mesh's geometry, to tie cached results (a basis file) to the mesh they
// were computed from.
#include <cstdint>

#include "lapmesh/mesh.h"

namespace lapmesh {

// 64-bit FNV-1a over n, m, the positions' IEEE-754 bytes (row by row) and the triangle ids
// (little-endian int32, row by row). Colours and normals are not part of it: they do not change
// any operator. Equal meshes hash equal on every platform lapmesh runs on.
std::uint64_t mesh_content_hash(const Mesh& mesh);

}  // namespace lapmesh
