#pragma once
// Internal: the report with the number of parts its face passes are split into given, so that
// tests can check that every split gives the same report.
#include "lapmesh/report.h"

namespace lapmesh::detail {

// Inputs: a cleaned mesh, its cleaning's stats, parts >= 1 (runs of whole faces, one per
// thread; any number gives the same report). mesh_report chooses it from the mesh's size and
// the threads.
MeshReport mesh_report(const Mesh& cleaned, const CleaningStats& cleaning, int parts);

}  // namespace lapmesh::detail
