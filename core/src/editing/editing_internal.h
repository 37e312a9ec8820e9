#pragma once
// Shared by editing.cpp and arap.cpp (not part of the public API): vertex roles and a
// factorised SPD system.
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "lapmesh/editing.h"
#include "spectrum/sparse_cholesky.h"

namespace lapmesh::detail {

// An EditRegion checked against the mesh and indexed both ways.
struct VertexRoles {
  std::vector<int> roi;           // sorted, unique
  std::vector<int> free;          // ROI minus anchors and handles, sorted
  std::vector<int> handles;       // in the caller's order
  std::vector<int> roi_index;     // per mesh vertex: position in roi, or -1
  std::vector<int> free_index;    // per mesh vertex: position in free, or -1
  std::vector<int> handle_index;  // per mesh vertex: position in handles, or -1
};

// Validates the region (see LaplacianEditor's constructor for the rules) and indexes it.
VertexRoles vertex_roles(const Mesh& mesh, const EditRegion& region);

// Throws ParameterError unless `targets` has one finite row per handle.
void check_handle_targets(const Eigen::MatrixX3d& targets, size_t handle_count);

// Bytes held by a container (its capacity), a sparse matrix, an index of vertex roles.
template <class T>
std::size_t bytes_of(const std::vector<T>& values) {
  return values.capacity() * sizeof(T);
}
std::size_t bytes_of(const Eigen::SparseMatrix<double>& matrix);
std::size_t bytes_of(const VertexRoles& roles);

// Factorises an editing system; throws ParameterError naming `what` when it is singular or not
// positive definite.
std::unique_ptr<SparseCholesky> factorise_system(const Eigen::SparseMatrix<double>& matrix,
                                                 const char* what, CholeskySolves solves);

}  // namespace lapmesh::detail
