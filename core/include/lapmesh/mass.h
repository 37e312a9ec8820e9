#pragma once
// Lumped (diagonal) mass matrices: the area each vertex stands for. Both kinds sum to the surface
// area; triangles that laplacian.h calls degenerate contribute nothing here either.
#include <string_view>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SparseCore>

namespace lapmesh {

enum class MassKind { voronoi, barycentric };

// "voronoi" or "barycentric"; anything else throws ParameterError.
MassKind parse_mass_kind(std::string_view name);
const char* to_string(MassKind kind);

// Per-vertex areas (the diagonal of the mass matrix).
// barycentric: a third of each incident triangle's area.
// voronoi: mixed Voronoi area (Meyer et al. 2003): for a non-obtuse triangle the Voronoi region
//   (|e_ij|^2 cot k + |e_ik|^2 cot j) / 8 at corner i; for an obtuse one, A/2 to the obtuse corner
//   and A/4 to the other two. A right angle counts as not obtuse.
// Inputs: positions (n x 3), triangles (m x 3). Output: n areas, each >= 0.
Eigen::VectorXd vertex_areas(MassKind kind, const Eigen::MatrixX3d& positions,
                             const Eigen::MatrixX3i& triangles);

// The same areas as an n x n diagonal sparse matrix M.
Eigen::SparseMatrix<double> mass_matrix(MassKind kind, const Eigen::MatrixX3d& positions,
                                        const Eigen::MatrixX3i& triangles);

// Total area of the non-degenerate triangles.
double surface_area(const Eigen::MatrixX3d& positions, const Eigen::MatrixX3i& triangles);

}  // namespace lapmesh
