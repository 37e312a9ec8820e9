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

// Validates the region (see LaplacianEditor's constructor for the rules) and indexes it; the
// rule that every free vertex is held is check_every_part_is_held's, once an operator is built.
VertexRoles vertex_roles(const Mesh& mesh, const EditRegion& region);

// Throws ParameterError when a connected part of the mesh holds free vertices but no constrained
// one (it could float). `adjacency`: an n x n operator whose pattern has every mesh edge (a
// Laplacian, explicit zeros kept); the search walks the free vertices and their neighbours only.
void check_every_part_is_held(const Eigen::SparseMatrix<double>& adjacency,
                              const VertexRoles& roles);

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
