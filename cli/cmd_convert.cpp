#include <cstdio>

#include "cli/commands.h"
#include "lapmesh/io/write_mesh.h"

namespace lapmesh::commands {

int convert(cli::Args& args) {
  WriteOptions options;
  options.draco = args.flag("--draco");
  const WeldOptions weld = cli::weld_option(args);
  const auto paths = args.positionals({"IN", "OUT"});
  const Mesh mesh = cli::load_mesh(paths[0], weld).mesh;
  write_mesh_file(mesh, paths[1], options);
  std::fprintf(stderr, "wrote %s (%d vertices, %d faces)\n", paths[1].c_str(), mesh.vertex_count(),
               mesh.face_count());
  return 0;
}

}  // namespace lapmesh::commands
