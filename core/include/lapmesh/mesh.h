#pragma once
// The plain triangle-mesh value every lapmesh algorithm takes.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace lapmesh {

struct Mesh {
  Eigen::MatrixX3d positions;  // n x 3
  Eigen::MatrixX3i triangles;  // m x 3, 0-based vertex ids, counter-clockwise
  Eigen::MatrixX3d colors;     // n x 3 linear RGB in [0, 1], or 0 rows when absent
  Eigen::MatrixX3d normals;    // n x 3 unit vectors, or 0 rows when absent
  // Set by clean_mesh (clean.h): for each vertex of the mesh as read, its id here (-1 when it was
  // dropped as unused), so results can be written back in the input's vertex layout. Empty for a
  // mesh that did not come from clean_mesh.
  Eigen::VectorXi input_vertex_ids;

  int vertex_count() const { return static_cast<int>(positions.rows()); }
  int face_count() const { return static_cast<int>(triangles.rows()); }
};

}  // namespace lapmesh
