#pragma once
// Sparse Laplace operators of a triangle mesh, in the positive semi-definite convention:
// L = D - W, so L is symmetric, its rows sum to zero and x^T L x >= 0.
#include <string_view>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SparseCore>

namespace lapmesh {

// graph: L = D - A; cotan: the cotangent Laplacian; robust: the cotangent Laplacian of the
// intrinsic Delaunay triangulation of the tufted cover (robust_laplacian.h), for non-manifold,
// degenerate and badly shaped triangles.
enum class LaplacianKind { graph, cotan, robust };

// "graph", "cotan" or "robust"; anything else throws ParameterError.
LaplacianKind parse_laplacian_kind(std::string_view name);
const char* to_string(LaplacianKind kind);

// Graph (topological) Laplacian L = D - A of the mesh's edge graph.
// Inputs: triangles (m x 3, ids < vertex_count), vertex_count n.
// Output: n x n, L_ij = -1 for every edge ij, L_ii = degree of i.
Eigen::SparseMatrix<double> graph_laplacian(const Eigen::MatrixX3i& triangles, int vertex_count);

// Cotangent Laplacian: L_ij = -(cot a_ij + cot b_ij) / 2 for the two angles opposite edge ij
// (only one on a boundary edge), L_ii = -sum_j L_ij.
// Degenerate rule: a triangle whose doubled area is at most 1e-12 times its longest edge squared
// (every angle's sine below ~1e-12) contributes nothing, so no cotangent is infinite or NaN; all
// other triangles, needles and caps included, contribute their exact cotangents, which keeps the
// operator consistent with its mass matrix (mass.h applies the same rule).
// Inputs: positions (n x 3), triangles (m x 3). Output: n x n symmetric, rows sum to 0.
Eigen::SparseMatrix<double> cotan_laplacian(const Eigen::MatrixX3d& positions,
                                            const Eigen::MatrixX3i& triangles);

// The chosen operator: graph_laplacian, cotan_laplacian or robust_laplacian's L. The robust
// Laplacian's mass comes from the same intrinsic triangulation: to have both without building it
// twice, use laplace_operators (operators.h).
Eigen::SparseMatrix<double> laplacian(LaplacianKind kind, const Eigen::MatrixX3d& positions,
                                      const Eigen::MatrixX3i& triangles);

// True when the triangle with these corners counts as degenerate under the rule above.
bool is_degenerate_triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                            const Eigen::Vector3d& c);

}  // namespace lapmesh
