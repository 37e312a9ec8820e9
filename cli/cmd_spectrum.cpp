#include <sys/resource.h>

#include <cstdio>

#include <nlohmann/json.hpp>

#include "lapmesh/error.h"
#include "lapmesh/io/basis_file.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/mesh_hash.h"
#include "lapmesh/spectrum.h"
#include "cli/commands.h"

namespace lapmesh::commands {
namespace {

SpectrumMethod parse_method(const std::string& name) {
  if (name == "auto") return SpectrumMethod::automatic;
  if (name == "block") return SpectrumMethod::block;
  if (name == "lanczos") return SpectrumMethod::lanczos;
  if (name == "dense") return SpectrumMethod::dense;
  throw ParameterError("--method must be auto, block, lanczos or dense (got '" + name + "')");
}

}  // namespace

int spectrum(cli::Args& args) {
  const LaplacianKind kind = parse_laplacian_kind(args.option("--laplacian").value_or("cotan"));
  const MassKind mass = parse_mass_kind(args.option("--mass").value_or("voronoi"));
  const auto k = args.int_option("--k");
  if (!k) throw ParameterError("--k K is required");
  SpectrumOptions options;
  options.k = *k;
  options.method = parse_method(args.option("--method").value_or("auto"));
  const auto json_path = args.option("--json");
  const auto basis_path = args.option("--basis");
  const std::string path = args.positionals({"MESH"})[0];
  const Mesh mesh = cli::load_mesh(path).mesh;

  int last_percent = -1;
  options.progress = [&](double fraction) {
    const int percent = static_cast<int>(fraction * 100);
    if (percent / 10 == last_percent / 10 && percent != 100) return;
    last_percent = percent;
    cli::print_progress("spectrum", fraction);
  };
  SpectrumTimings timings;
  const Eigenbasis basis = compute_eigenbasis(mesh, kind, mass, options, &timings);

  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  nlohmann::json json;
  json["vertices"] = mesh.vertex_count();
  json["laplacian"] = to_string(kind);
  json["mass"] = kind == LaplacianKind::graph ? "identity" : to_string(mass);
  json["k"] = basis.size();
  json["eigenvalues"] = std::vector<double>(basis.eigenvalues.data(),
                                            basis.eigenvalues.data() + basis.eigenvalues.size());
  json["seconds"] = {{"assembly", timings.assembly_seconds},
                     {"factorization", timings.factorization_seconds},
                     {"iterations", timings.iteration_seconds}};
  json["peak_memory_mb"] = static_cast<double>(usage.ru_maxrss) / 1024.0;
  if (basis_path) write_file_bytes(*basis_path, write_basis_file(basis, mesh_content_hash(mesh)));
  const std::string text = json.dump(2) + "\n";
  if (json_path)
    write_file_bytes(*json_path, text);
  else
    std::fwrite(text.data(), 1, text.size(), stdout);
  return 0;
}

}  // namespace lapmesh::commands
