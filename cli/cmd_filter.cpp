#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <variant>

#include "cli/commands.h"
#include "lapmesh/error.h"
#include "lapmesh/filters.h"
#include "lapmesh/io/basis_file.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/mesh_hash.h"
#include "lapmesh/spectrum.h"
#include "requests/requests.h"

namespace lapmesh::commands {
namespace {

// The filter request's fields (requests.h) and the CLI's own options: where the eigenbasis comes
// from (--basis, --basis-k) and where the result goes. Read from a copy of the arguments, once
// without limits (every option checked before the mesh is read) and once with the mesh's.
struct FilterCommand {
  requests::FilterSpec spec;
  bool named_laplacian = false, named_mass = false;  // to check against a basis file
  std::optional<std::string> basis_path;
  std::optional<int> basis_k;
  std::string out, mesh_path;
  WeldOptions weld;
};

FilterCommand parse_command(cli::Args args, const requests::Limits& limits) {
  FilterCommand command;
  command.named_laplacian = args.given("--laplacian");
  command.named_mass = args.given("--mass");
  requests::OptionFields fields(args);
  command.spec = requests::parse_filter(fields, limits);
  const auto* spectral = std::get_if<requests::SpectralFilter>(&command.spec);
  if (spectral) {
    command.basis_path = args.option("--basis");
    command.basis_k = args.int_option("--basis-k");
  }
  const auto out = args.option("--out");
  if (!out) throw ParameterError("--out OUT is required");
  command.out = *out;
  command.weld = cli::weld_option(args);
  command.mesh_path = args.positionals({"MESH"})[0];
  // Parameter errors first, before any eigenpair is computed.
  if (command.basis_k && *command.basis_k < requests::pairs_needed(*spectral))
    throw ParameterError("--basis-k " + std::to_string(*command.basis_k) + " is smaller than the " +
                         std::to_string(requests::pairs_needed(*spectral)) + " eigenpairs a " +
                         requests::type_name(command.spec) + " filter needs");
  return command;
}

Eigenbasis load_basis(const FilterCommand& command, const requests::SpectralFilter& spec,
                      const Mesh& mesh) {
  const std::string& path = *command.basis_path;
  std::uint64_t hash = 0;
  Eigenbasis basis = read_basis_path(path, &hash);
  if (hash != mesh_content_hash(mesh) || basis.vertex_count() != mesh.vertex_count())
    throw InputError("the basis in '" + path +
                     "' was computed for another mesh (its mesh hash "
                     "does not match this mesh's)");
  if (command.named_laplacian && spec.laplacian != basis.laplacian)
    throw ParameterError(std::string("--laplacian ") + to_string(spec.laplacian) +
                         " but the basis in '" + path + "' is of the " +
                         to_string(basis.laplacian) + " Laplacian");
  if (command.named_mass && basis.laplacian == LaplacianKind::cotan && spec.mass != basis.mass_kind)
    throw ParameterError(std::string("--mass ") + to_string(spec.mass) + " but the basis in '" +
                         path + "' uses the " + to_string(basis.mass_kind) + " mass");
  return basis;
}

// Without --basis the eigenbasis is computed: --basis-k pairs, else requests::spectrum_for's.
Eigen::MatrixX3d spectral_filter(const Mesh& mesh, const FilterCommand& command,
                                 const requests::SpectralFilter& spec) {
  Eigenbasis basis;
  if (command.basis_path) {
    basis = load_basis(command, spec, mesh);
  } else {
    requests::SpectrumSpec spectrum = requests::spectrum_for(spec);
    spectrum.k = command.basis_k.value_or(spectrum.k);
    SpectrumOptions options;
    options.progress = [](double fraction) { cli::print_progress("spectrum", fraction); };
    basis = requests::apply_spectrum(spectrum, mesh, options);
  }
  if (command.basis_k) {
    if (*command.basis_k > basis.size())
      throw ParameterError("--basis-k " + std::to_string(*command.basis_k) + " but the basis has " +
                           std::to_string(basis.size()) + " eigenpairs");
    // Its first k pairs; only the heat kernel notices, the other filters read just the
    // frequencies they change.
    keep_first_pairs(basis, *command.basis_k);
  }
  // A float32 file is used as stored; the request's float32 rounds a float64 basis first.
  if (spec.basis_precision == BasisPrecision::float32)
    basis = with_precision(std::move(basis), BasisPrecision::float32);
  return requests::apply_spectral_filter(spec, basis, spectral_coefficients(basis, mesh.positions),
                                         mesh.positions);
}

}  // namespace

int filter(cli::Args& args) {
  const auto first = parse_command(args, {});
  Mesh mesh = cli::load_mesh(first.mesh_path, first.weld).mesh;
  const FilterCommand command = parse_command(args, {.vertices = mesh.vertex_count()});
  const auto* spectral = std::get_if<requests::SpectralFilter>(&command.spec);
  mesh.positions =
      spectral ? spectral_filter(mesh, command, *spectral)
               : requests::apply_smoothing(std::get<requests::Smoothing>(command.spec), mesh);
  mesh.normals.resize(0, 3);  // the input's normals no longer fit the moved surface
  write_mesh_file(mesh, command.out);
  std::fprintf(stderr, "wrote %s (%d vertices, %d faces)\n", command.out.c_str(),
               mesh.vertex_count(), mesh.face_count());
  return 0;
}

}  // namespace lapmesh::commands
