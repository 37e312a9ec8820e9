#pragma once
// What the service's cached objects hold in memory, charged to the cache's budget (cache.h).
#include <cstddef>

#include <Eigen/SparseCore>

#include "lapmesh/mesh.h"

namespace lapmesh::server {

// A mesh's arrays and its kept input layout (lapmesh/io/layout.h), in bytes.
std::size_t mesh_bytes(const Mesh& mesh);

// A sparse matrix's values, inner and outer indices, in bytes.
std::size_t sparse_bytes(const Eigen::SparseMatrix<double>& matrix);

}  // namespace lapmesh::server
