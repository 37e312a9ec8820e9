#include <cstdio>

#include "cli/commands.h"
#include "requests/json_encode.h"

namespace lapmesh::commands {

int info(cli::Args& args) {
  const bool json = args.flag("--json");
  const WeldOptions weld = cli::weld_option(args);
  const std::string path = args.positionals({"MESH"})[0];
  const MeshReport r = cli::load_mesh(path, weld).report;
  if (json) {
    std::printf("%s\n", to_json(r).dump(2).c_str());
    return 0;
  }
  std::printf("%s\n", path.c_str());
  std::printf("  vertices                %d\n  faces                   %d\n", r.vertices, r.faces);
  std::printf("  components              %d\n  boundary loops          %d\n", r.components,
              r.boundary_loops);
  std::printf("  non-manifold edges      %d\n  non-manifold vertices   %d\n", r.non_manifold_edges,
              r.non_manifold_vertices);
  std::printf(
      "  degenerate faces        %d\n  negative cotan weights  %d\n  welded vertices         %d\n",
      r.degenerate_faces, r.negative_cotan_weights, r.welded_vertices);
  std::printf("  unreferenced (removed)  %d\n", r.removed_unreferenced_vertices);
  std::printf("  bbox                    [%g %g %g] - [%g %g %g]\n", r.bbox_min.x(), r.bbox_min.y(),
              r.bbox_min.z(), r.bbox_max.x(), r.bbox_max.y(), r.bbox_max.z());
  std::printf("  area                    %.9g\n", r.area);
  for (const std::string& warning : r.warnings) std::printf("  warning: %s\n", warning.c_str());
  return 0;
}

}  // namespace lapmesh::commands
