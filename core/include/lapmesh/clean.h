#pragma once
// Cleaning that every mesh goes through before any operator is built: welding, then dropping
// faces with a repeated vertex id and vertices no face uses.
#include "lapmesh/mesh.h"

namespace lapmesh {

// How vertices of the input that share a position become one vertex.
struct WeldOptions {
  enum class Mode {
    off,        // every input vertex stays a vertex of its own
    exact,      // bit-identical positions (-0 and +0 alike) are one vertex
    tolerance,  // positions within `tolerance` x the bounding-box diagonal are one vertex
  };
  Mode mode = Mode::exact;
  double tolerance = 0.0;  // relative to the diagonal of the referenced vertices' bounding box
};

struct CleaningStats {
  int welded_vertices = 0;  // input vertices merged into an earlier one at (nearly) its position
  int removed_unreferenced_vertices = 0;
  int removed_repeated_index_faces = 0;  // faces such as (a, a, b), also those made so by welding
};

// For each input vertex that a face uses, the input vertex it is welded to: the lowest input id
// of its group (itself when it is welded to none), so the result depends on the input only.
// Unused vertices map to themselves. Exact welding hashes positions (O(n)); tolerance welding
// hashes them into a grid of cells twice the tolerance wide and unites every pair of used
// vertices at most the tolerance apart, transitively (a chain of near points is one vertex).
// Input: mesh with valid indices. Output: n ids.
Eigen::VectorXi weld_targets(const Mesh& mesh, const WeldOptions& weld);

// Welds (weld_targets: a group becomes its lowest input vertex, with that vertex's position,
// colour and normal), then drops faces with a repeated vertex id and vertices no face uses. The
// remaining vertices keep their input order (so cleaned ids are the ids of the groups' lowest
// input vertices with the gaps closed). The result's input_vertex_ids maps every input vertex to
// its cleaned id.
// Input: mesh with valid indices. Output: cleaned mesh; stats if non-null.
Mesh clean_mesh(const Mesh& mesh, CleaningStats* stats = nullptr, const WeldOptions& weld = {});
// The same, taking the mesh's arrays as they are when nothing is welded, dropped or unused (a
// large scan's usual case) instead of copying them.
Mesh clean_mesh(Mesh&& mesh, CleaningStats* stats = nullptr, const WeldOptions& weld = {});

}  // namespace lapmesh
