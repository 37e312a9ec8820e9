#pragma once
// Cleaning that every mesh goes through before any operator is built.
#include "lapmesh/mesh.h"

namespace lapmesh {

struct CleaningStats {
  int removed_unreferenced_vertices = 0;
  int removed_repeated_index_faces = 0;  // faces such as (a, a, b): no triangle at all
};

// Drops faces with a repeated vertex id and vertices no face uses; the remaining vertices keep
// their input order (so the cleaned ids are the input ids with the gaps closed). Colours and
// normals follow their vertices.
// Input: mesh with valid indices. Output: cleaned mesh; stats if non-null.
Mesh clean_mesh(const Mesh& mesh, CleaningStats* stats = nullptr);

}  // namespace lapmesh
