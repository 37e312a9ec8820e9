#include <sys/resource.h>

#include <cstdio>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "lapmesh/error.h"
#include "lapmesh/io/basis_file.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/mesh_hash.h"
#include "lapmesh/spectrum.h"
#include "requests/requests.h"

namespace lapmesh::commands {
namespace {

SpectrumMethod parse_method(const std::string& name) {
  if (name == "auto") return SpectrumMethod::automatic;
  if (name == "block") return SpectrumMethod::block;
  if (name == "lanczos") return SpectrumMethod::lanczos;
  if (name == "dense") return SpectrumMethod::dense;
  throw ParameterError("--method must be auto, block, lanczos or dense (got '" + name + "')");
}

// The spectrum request's fields (requests.h) and the CLI's own options, read from a copy of the
// arguments so that they can be read once without limits (every option checked before the mesh is
// read) and once with the mesh's.
struct SpectrumCommand {
  requests::SpectrumSpec spec;
  SpectrumMethod method;
  std::optional<std::string> json_path, basis_path;
  std::string mesh_path;
  WeldOptions weld;
};

SpectrumCommand parse_command(cli::Args args, const requests::Limits& limits) {
  requests::OptionFields fields(args);
  SpectrumCommand command;
  command.spec = requests::parse_spectrum(fields, limits);
  command.method = parse_method(args.option("--method").value_or("auto"));
  command.json_path = args.option("--json");
  command.basis_path = args.option("--basis");
  // The spectrum's --basis-precision (requests::SpectrumSpec) is how the --basis file stores Phi.
  if (command.spec.basis_precision != BasisPrecision::float64 && !command.basis_path)
    throw ParameterError("--basis-precision applies to the file --basis writes; give --basis");
  command.weld = cli::weld_option(args);
  command.mesh_path = args.positionals({"MESH"})[0];
  return command;
}

}  // namespace

int spectrum(cli::Args& args) {
  const auto first = parse_command(args, {});
  const Mesh mesh = cli::load_mesh(first.mesh_path, first.weld).mesh;
  const SpectrumCommand command = parse_command(args, {.vertices = mesh.vertex_count()});
  const LaplacianKind kind = command.spec.laplacian;
  SpectrumOptions options;
  options.method = command.method;
  const auto& json_path = command.json_path;
  const auto& basis_path = command.basis_path;

  int last_percent = -1;
  options.progress = [&](double fraction) {
    const int percent = static_cast<int>(fraction * 100);
    if (percent / 10 == last_percent / 10 && percent != 100) return;
    last_percent = percent;
    cli::print_progress("spectrum", fraction);
  };
  SpectrumTimings timings;
  const Eigenbasis basis = requests::apply_spectrum(command.spec, mesh, options, &timings);

  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  nlohmann::json json;
  json["vertices"] = mesh.vertex_count();
  json["laplacian"] = to_string(kind);
  json["mass"] = kind == LaplacianKind::graph ? "identity" : to_string(command.spec.mass);
  json["k"] = basis.size();  // more than asked when k cut a cluster, which is returned whole
  json["requested_k"] = command.spec.k;
  if (basis.size() > command.spec.k)
    std::fprintf(stderr, "spectrum: %s\n",
                 requests::cluster_note(command.spec.k, basis.size()).c_str());
  json["eigenvalues"] = std::vector<double>(basis.eigenvalues.data(),
                                            basis.eigenvalues.data() + basis.eigenvalues.size());
  json["seconds"] = {{"assembly", timings.assembly_seconds},
                     {"factorization", timings.factorization_seconds},
                     {"iterations", timings.iteration_seconds}};
  json["peak_memory_mb"] = static_cast<double>(usage.ru_maxrss) / 1024.0;
  if (basis_path)
    write_file_bytes(*basis_path,
                     write_basis_file(basis, mesh_content_hash(mesh), basis.precision()));
  const std::string text = json.dump(2) + "\n";
  if (json_path)
    write_file_bytes(*json_path, text);
  else
    std::fwrite(text.data(), 1, text.size(), stdout);
  return 0;
}

}  // namespace lapmesh::commands
