#pragma once
// The facts a person wants to know about a mesh before trusting its spectrum.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lapmesh/clean.h"
#include "lapmesh/mesh.h"

namespace lapmesh {

struct MeshReport {
  int vertices = 0;
  int faces = 0;
  int components = 0;             // faces connected through shared vertices
  int boundary_loops = 0;         // connected pieces of the graph of edges used by one face
  int non_manifold_edges = 0;     // edges used by more than two faces
  int non_manifold_vertices = 0;  // vertices whose faces form more than one edge-connected fan
  int degenerate_faces = 0;       // zero-area faces (laplacian.h's rule)
  // Edges whose cotangent weight (cot a + cot b) / 2 is negative (below -1e-12, past rounding):
  // obtuse angles opposite them. The cotangent Laplacian is then not a positive-weight
  // operator (no maximum principle); the robust Laplacian (robust_laplacian.h) has none.
  int negative_cotan_weights = 0;
  int welded_vertices = 0;  // input vertices merged into another (clean.h)
  int removed_unreferenced_vertices = 0;
  int removed_repeated_index_faces = 0;
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();
  double area = 0.0;
  std::vector<std::string> warnings;
};

// Inputs: a cleaned mesh (clean.h) and the stats its cleaning produced.
MeshReport mesh_report(const Mesh& cleaned, const CleaningStats& cleaning = {});

}  // namespace lapmesh
