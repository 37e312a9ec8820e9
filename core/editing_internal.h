#pragma once
// Shared by editing.cpp and arap.cpp (not part of the public API): vertex roles and a
// factorised SPD system.
#include <mutex>
#include <vector>

#include <Eigen/CholmodSupport>
#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "core/editing.h"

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

// Sparse Cholesky (CHOLMOD) of a symmetric positive definite matrix, factorised once.
class SparseCholesky {
 public:
  // Throws ParameterError naming `what` when the matrix is not positive definite.
  SparseCholesky(const Eigen::SparseMatrix<double>& matrix, const char* what);
  // A^-1 rhs. Serialised: CHOLMOD's workspace is shared between calls.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& rhs) const;

 private:
  Eigen::CholmodDecomposition<Eigen::SparseMatrix<double>, Eigen::Lower> factor_;
  mutable std::mutex mutex_;
};

}  // namespace lapmesh::detail
