#include <cstdio>
#include <filesystem>

#include "cli/commands.h"
#include "lapmesh/error.h"
#include "lapmesh/io/matrix_market.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/operators.h"

namespace lapmesh::commands {

int operators(cli::Args& args) {
  const LaplacianKind kind = parse_laplacian_kind(args.option("--laplacian").value_or("cotan"));
  const MassKind mass = parse_mass_kind(args.option("--mass").value_or("voronoi"));
  const auto out = args.option("--out");
  if (!out) throw ParameterError("--out DIR is required");
  const WeldOptions weld = cli::weld_option(args);
  const std::string path = args.positionals({"MESH"})[0];
  const Mesh mesh = cli::load_mesh(path, weld).mesh;

  std::error_code ec;
  std::filesystem::create_directories(*out, ec);
  if (ec) throw ParameterError("cannot create '" + *out + "': " + ec.message());
  // L and M together: the robust Laplacian's come from one intrinsic triangulation. The graph
  // Laplacian's file still holds the mesh's --mass (its spectrum uses M = I).
  const LaplaceOperators ops = laplace_operators(kind, mass, mesh.positions, mesh.triangles);
  write_file_bytes((std::filesystem::path(*out) / "laplacian.mtx").string(),
                   write_matrix_market(ops.laplacian));
  write_file_bytes((std::filesystem::path(*out) / "mass.mtx").string(),
                   write_matrix_market(kind == LaplacianKind::graph
                                           ? mass_matrix(mass, mesh.positions, mesh.triangles)
                                           : diagonal_matrix(ops.mass)));
  std::fprintf(stderr, "wrote %s/laplacian.mtx (%s) and %s/mass.mtx (%s), %d vertices\n",
               out->c_str(), to_string(kind), out->c_str(), to_string(mass_kind_used(kind, mass)),
               mesh.vertex_count());
  return 0;
}

}  // namespace lapmesh::commands
