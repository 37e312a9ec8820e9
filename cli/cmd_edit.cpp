#include <cstdio>
#include <string>

#include "cli/commands.h"
#include "lapmesh/error.h"
#include "lapmesh/io/write_mesh.h"
#include "requests/requests.h"

namespace lapmesh::commands {
namespace {

// The edit request's fields (requests.h) and where the result goes, read from a copy of the
// arguments: once without limits (every option checked before the mesh is read), once with the
// mesh's.
struct EditCommand {
  requests::EditSpec spec;
  std::string out, mesh_path;
  WeldOptions weld;
};

EditCommand parse_command(cli::Args args, const requests::Limits& limits) {
  EditCommand command;
  requests::OptionFields fields(args);
  command.spec = requests::parse_edit(fields, limits);
  const auto out = args.option("--out");
  if (!out) throw ParameterError("--out OUT is required");
  command.out = *out;
  command.weld = cli::weld_option(args);
  command.mesh_path = args.positionals({"MESH"})[0];
  return command;
}

}  // namespace

int edit(cli::Args& args) {
  const auto first = parse_command(args, {});
  Mesh mesh = cli::load_mesh(first.mesh_path, first.weld).mesh;
  const EditCommand command = parse_command(args, {.vertices = mesh.vertex_count()});
  const requests::EditOutcome outcome = requests::apply_edit(command.spec, mesh);
  if (command.spec.method != requests::EditMethod::arap)
    std::fprintf(stderr, "Laplacian editing (%s): %d free vertices\n",
                 to_string(command.spec.laplacian), outcome.free_vertices);
  else
    std::fprintf(stderr,
                 "ARAP: %d free vertices, %d iteration(s)%s, energy %.6g -> %.6g (before the last "
                 "step)\n",
                 outcome.free_vertices, outcome.iterations, outcome.converged ? ", converged" : "",
                 outcome.energies.empty() ? 0.0 : outcome.energies.front(),
                 outcome.energies.empty() ? 0.0 : outcome.energies.back());
  mesh.positions = outcome.positions;
  mesh.normals.resize(0, 3);  // the rest shape's normals no longer fit
  write_mesh_file(mesh, command.out);
  std::fprintf(stderr, "wrote %s (%d vertices, %d faces)\n", command.out.c_str(),
               mesh.vertex_count(), mesh.face_count());
  return 0;
}

}  // namespace lapmesh::commands
