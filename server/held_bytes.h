#pragma once
// What the service's cached objects hold in memory, charged to the cache's budget (cache.h).
#include <cstddef>
#include <string>

#include <Eigen/SparseCore>

#include "lapmesh/mesh.h"
#include "lapmesh/spectrum.h"

namespace lapmesh::server {

// A mesh's arrays and its kept input layout (lapmesh/io/layout.h), in bytes.
std::size_t mesh_bytes(const Mesh& mesh);

// An eigenbasis's eigenvalues, mass and Phi at the precision it is held (a float32 one: half), in
// bytes.
std::size_t basis_bytes(const Eigenbasis& basis);

// A sparse matrix's values, inner and outer indices, in bytes.
std::size_t sparse_bytes(const Eigen::SparseMatrix<double>& matrix);

// What malloc takes for a block of `bytes` (glibc: an 8-byte header, 16-byte steps, 32 at least).
constexpr std::size_t allocation_bytes(std::size_t bytes) {
  const std::size_t chunk = (bytes + 8 + 15) & ~std::size_t{15};
  return chunk < 32 ? 32 : chunk;
}

// What a string holds beyond its own object: its buffer when it is not the inline one.
std::size_t string_heap_bytes(const std::string& text);

// At most `limit` bytes (at least 4) of the text, cut before a UTF-8 character's start and ended
// with an ellipsis when cut: a field's bound set where it is made.
std::string capped_utf8(std::string text, std::size_t limit);

}  // namespace lapmesh::server
