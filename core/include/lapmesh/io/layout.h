#pragma once
// What of an input file a result keeps besides its geometry: the vertex layout as written (every
// split copy of a welded vertex), texture coordinates, colours, materials and images.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "lapmesh/mesh.h"

namespace lapmesh {

struct SourceLayout {
  // glTF/GLB input: the input flattened into one GLB (one node, one primitive per triangle
  // primitive of the default scene with its material; POSITION in scene coordinates, TEXCOORD_n
  // and COLOR_n as float; materials, textures, samplers and images embedded). Its vertices are
  // the input's vertices as read, in order. Empty for other inputs.
  std::string glb;
  // OBJ input: the vt coordinates and, per triangle as read, the input vertex ids of its corners
  // and their vt ids (0-based). 0 rows for other inputs.
  Eigen::MatrixX2d texcoords;
  Eigen::MatrixX3i corners;
  Eigen::MatrixX3i corner_texcoords;

  // How many input vertices the layout describes.
  int vertex_count = 0;
};

// The layout vertex -> vertex-of-mesh map: mesh.input_vertex_ids when it fits the layout, the
// identity for an uncleaned mesh of the layout's size. Empty when the mesh does not fit its layout
// (another topology, e.g. after subdivision): writers then write the mesh alone.
Eigen::VectorXi layout_vertex_ids(const Mesh& mesh);

// The values of _WELDED_ID, the attribute by which a GLB written in its input's layout names each
// vertex's welded vertex (what a viewer needs to put per-vertex results on the vertices it draws):
// VEC2 of UNSIGNED_SHORT, an id's low 16 bits then its high 16 bits, so that every id up to
// 2^32 - 2 is exact; none (-1) is 0xFFFF, 0xFFFF. glTF forbids UNSIGNED_INT in application-specific
// attributes and float32 is exact only up to 2^24. Input: ids (layout vertex -> mesh vertex, or
// -1). Output: 2 * ids.size() values.
std::vector<uint16_t> welded_id_pairs(const Eigen::Ref<const Eigen::VectorXi>& ids);

}  // namespace lapmesh
