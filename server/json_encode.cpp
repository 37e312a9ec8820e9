#include "server/json_encode.h"

namespace lapmesh {

nlohmann::json to_json(const MeshReport& r) {
  return {
      {"vertices", r.vertices},
      {"faces", r.faces},
      {"components", r.components},
      {"boundary_loops", r.boundary_loops},
      {"non_manifold_edges", r.non_manifold_edges},
      {"non_manifold_vertices", r.non_manifold_vertices},
      {"degenerate_faces", r.degenerate_faces},
      {"removed_unreferenced_vertices", r.removed_unreferenced_vertices},
      {"removed_repeated_index_faces", r.removed_repeated_index_faces},
      {"bbox",
       {{"min", {r.bbox_min.x(), r.bbox_min.y(), r.bbox_min.z()}},
        {"max", {r.bbox_max.x(), r.bbox_max.y(), r.bbox_max.z()}}}},
      {"area", r.area},
      {"warnings", r.warnings},
  };
}

}  // namespace lapmesh
