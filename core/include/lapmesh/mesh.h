#pragma once
// The plain triangle-mesh value every lapmesh algorithm takes.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>

namespace lapmesh {

struct SourceLayout;  // lapmesh/io/layout.h

struct Mesh {
  Eigen::MatrixX3d positions;  // n x 3
  Eigen::MatrixX3i triangles;  // m x 3, 0-based vertex ids, counter-clockwise
  Eigen::MatrixX3d colors;     // n x 3 linear RGB in [0, 1], or 0 rows when absent
  Eigen::MatrixX3d normals;    // n x 3 unit vectors, or 0 rows when absent
  // Set by clean_mesh (clean.h): for each vertex of the mesh as read, its id here (-1 when it was
  // dropped as unused), so results can be written back in the input's vertex layout. Empty for a
  // mesh that did not come from clean_mesh.
  Eigen::VectorXi input_vertex_ids;
  // Set by the readers of files whose vertex layout and attributes a result should keep (a
  // glTF/GLB with materials, TEXCOORD_n or COLOR_n; an OBJ with vt); null otherwise. Copies of
  // the mesh share it, and the GLB/OBJ writers put new positions into it through
  // input_vertex_ids (lapmesh/io/layout.h).
  std::shared_ptr<const SourceLayout> layout;

  int vertex_count() const { return static_cast<int>(positions.rows()); }
  int face_count() const { return static_cast<int>(triangles.rows()); }
};

}  // namespace lapmesh
