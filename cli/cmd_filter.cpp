#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "lapmesh/error.h"
#include "lapmesh/filters.h"
#include "lapmesh/io/basis_file.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/mass.h"
#include "lapmesh/mesh_hash.h"
#include "lapmesh/smoothing.h"
#include "lapmesh/spectrum.h"
#include "cli/commands.h"

namespace lapmesh::commands {
namespace {

enum class SmoothingMethod { explicit_steps, implicit_solves, taubin };

SmoothingMethod parse_smoothing_method(const std::string& name) {
  if (name == "explicit") return SmoothingMethod::explicit_steps;
  if (name == "implicit") return SmoothingMethod::implicit_solves;
  if (name == "taubin") return SmoothingMethod::taubin;
  throw ParameterError("unknown smoothing '" + name + "' (expected explicit, implicit or taubin)");
}

struct SmoothingRequest {
  SmoothingMethod method;
  SmoothingWeights weights;
  MassKind mass;
  int iterations;
  double lambda, mu;
  std::optional<double> t;
};

SmoothingRequest parse_smoothing(cli::Args& args, const std::string& method) {
  SmoothingRequest request;
  request.method = parse_smoothing_method(method);
  request.weights = parse_smoothing_weights(args.option("--weights").value_or("uniform"));
  request.mass = parse_mass_kind(args.option("--mass").value_or("voronoi"));
  const auto iterations = args.int_option("--iterations");
  if (!iterations) throw ParameterError("--smooth needs --iterations N");
  request.iterations = *iterations;
  // Only the options of the chosen method are read, so the others are reported as unknown.
  request.lambda = request.method == SmoothingMethod::implicit_solves
                       ? 0.0
                       : args.double_option("--lambda").value_or(0.5);
  request.mu = request.method == SmoothingMethod::taubin
                   ? args.double_option("--mu").value_or(-0.53)
                   : 0.0;
  if (request.method == SmoothingMethod::implicit_solves) request.t = args.double_option("--t");
  return request;
}

Eigen::MatrixX3d smooth(const Mesh& mesh, const SmoothingRequest& request) {
  switch (request.method) {
    case SmoothingMethod::explicit_steps:
      return explicit_smoothing(mesh, request.weights, request.lambda, request.iterations);
    case SmoothingMethod::taubin:
      return taubin_smoothing(mesh, request.weights, request.lambda, request.mu,
                              request.iterations);
    case SmoothingMethod::implicit_solves:
      return implicit_smoothing(mesh, request.weights,
                                request.t.value_or(default_implicit_time_step(mesh, request.weights)),
                                request.iterations, request.mass);
  }
  throw ParameterError("unknown smoothing method");
}

// A spectral filter request: which filter, its parameters, and where its basis comes from.
struct SpectralRequest {
  std::string filter;  // "--lowpass", "--bandreject", "--heat" or "--gains"
  int lowpass_keep = 0;
  std::vector<int> frequencies;
  double heat_t = 0.0;
  std::vector<double> gains;
  std::optional<std::string> laplacian, mass;  // as given, checked against a basis file
  std::optional<int> k;
  std::optional<std::string> basis_path;
};

std::vector<std::string> split_list(const std::string& text, const char* option) {
  std::vector<std::string> items;
  for (size_t start = 0;;) {
    const size_t comma = text.find(',', start);
    items.push_back(text.substr(start, comma == std::string::npos ? comma : comma - start));
    if (items.back().empty())
      throw ParameterError(std::string(option) + ": expected a comma-separated list, got '" +
                           text + "'");
    if (comma == std::string::npos) return items;
    start = comma + 1;
  }
}

SpectralRequest parse_spectral(cli::Args& args) {
  SpectralRequest request;
  std::string value;
  for (const char* name : {"--lowpass", "--bandreject", "--heat", "--gains"}) {
    const auto given = args.option(name);
    if (!given) continue;
    if (!request.filter.empty())
      throw ParameterError("choose one filter: " + request.filter + " and " + name +
                           " were both given");
    request.filter = name;
    value = *given;
  }
  if (request.filter.empty())
    throw ParameterError("choose a filter: --lowpass K, --bandreject I,J,..., --heat T, "
                         "--gains G0,G1,... or --smooth explicit|implicit|taubin");
  if (request.filter == "--lowpass") {
    request.lowpass_keep = cli::parse_int(value, "--lowpass");
  } else if (request.filter == "--bandreject") {
    for (const std::string& item : split_list(value, "--bandreject"))
      request.frequencies.push_back(cli::parse_int(item, "--bandreject"));
  } else if (request.filter == "--heat") {
    request.heat_t = cli::parse_double(value, "--heat");
  } else {
    for (const std::string& item : split_list(value, "--gains"))
      request.gains.push_back(cli::parse_double(item, "--gains"));
  }
  request.laplacian = args.option("--laplacian");
  request.mass = args.option("--mass");
  request.k = args.int_option("--k");
  request.basis_path = args.option("--basis");
  return request;
}

// How many eigenpairs the filter reads. The heat kernel changes every frequency and has no
// natural cut, so it takes --k or the eigensolver's default.
int frequencies_needed(const SpectralRequest& request) {
  if (request.filter == "--lowpass") return request.lowpass_keep;
  if (request.filter == "--bandreject")
    return *std::max_element(request.frequencies.begin(), request.frequencies.end()) + 1;
  if (request.filter == "--gains") return static_cast<int>(request.gains.size());
  return request.k.value_or(SpectrumOptions{}.k);
}

Eigenbasis load_basis(const SpectralRequest& request, const Mesh& mesh) {
  const std::string& path = *request.basis_path;
  std::uint64_t hash = 0;
  Eigenbasis basis = read_basis_file(read_file_bytes(path), &hash);
  if (hash != mesh_content_hash(mesh) || basis.vertex_count() != mesh.vertex_count())
    throw InputError("the basis in '" + path + "' was computed for another mesh (its mesh hash "
                     "does not match this mesh's)");
  if (request.laplacian && parse_laplacian_kind(*request.laplacian) != basis.laplacian)
    throw ParameterError("--laplacian " + *request.laplacian + " but the basis in '" + path +
                         "' is of the " + to_string(basis.laplacian) + " Laplacian");
  if (request.mass && basis.laplacian == LaplacianKind::cotan &&
      parse_mass_kind(*request.mass) != basis.mass_kind)
    throw ParameterError("--mass " + *request.mass + " but the basis in '" + path +
                         "' uses the " + to_string(basis.mass_kind) + " mass");
  return basis;
}

Eigen::MatrixX3d spectral_filter(const Mesh& mesh, const SpectralRequest& request) {
  // Parameter errors first, before any eigenpair is computed.
  if (request.filter == "--lowpass" && request.lowpass_keep < 1)
    throw ParameterError("--lowpass: the number of frequencies kept must be at least 1, got " +
                         std::to_string(request.lowpass_keep));
  for (int i : request.frequencies)
    if (i < 0) throw ParameterError("--bandreject: frequency " + std::to_string(i) + " is negative");
  if (request.filter == "--heat") heat_gains(Eigen::VectorXd(), request.heat_t);  // checks t
  const int needed = frequencies_needed(request);
  if (request.k && (*request.k < 1 || *request.k < needed))
    throw ParameterError("--k " + std::to_string(*request.k) + " is smaller than the " +
                         std::to_string(std::max(needed, 1)) + " frequencies " + request.filter +
                         " needs");

  Eigenbasis basis;
  if (request.basis_path) {
    basis = load_basis(request, mesh);
  } else {
    SpectrumOptions options;
    options.k = request.k.value_or(needed);
    options.progress = [](double fraction) { cli::print_progress("spectrum", fraction); };
    basis = compute_eigenbasis(mesh, parse_laplacian_kind(request.laplacian.value_or("cotan")),
                               parse_mass_kind(request.mass.value_or("voronoi")), options);
  }
  const int k = request.k.value_or(basis.size());
  if (k > basis.size() || needed > basis.size())
    throw ParameterError("the basis has " + std::to_string(basis.size()) + " eigenpairs but " +
                         request.filter + " needs " + std::to_string(std::max(k, needed)));
  // --k below the basis size uses its first k pairs; only the heat kernel notices, the other
  // filters read just the frequencies they change.
  basis.eigenvalues.conservativeResize(k);
  basis.vectors.conservativeResize(Eigen::NoChange, k);

  const Eigen::MatrixX3d coefficients = spectral_coefficients(basis, mesh.positions);
  if (request.filter == "--lowpass")
    return lowpass_filter(basis, coefficients, request.lowpass_keep);
  Eigen::VectorXd gains;
  if (request.filter == "--bandreject")
    gains = bandreject_gains(basis.size(), request.frequencies);
  else if (request.filter == "--heat")
    gains = heat_gains(basis.eigenvalues, request.heat_t);
  else
    gains = Eigen::Map<const Eigen::VectorXd>(request.gains.data(),
                                              static_cast<Eigen::Index>(request.gains.size()));
  return transfer_filter(basis, mesh.positions, coefficients, gains);
}

}  // namespace

int filter(cli::Args& args) {
  const auto out = args.option("--out");
  if (!out) throw ParameterError("--out OUT is required");
  const auto method = args.option("--smooth");
  std::optional<SmoothingRequest> smoothing;
  std::optional<SpectralRequest> spectral;
  if (method)
    smoothing = parse_smoothing(args, *method);
  else
    spectral = parse_spectral(args);
  const std::string path = args.positionals({"MESH"})[0];
  Mesh mesh = cli::load_mesh(path).mesh;

  mesh.positions = smoothing ? smooth(mesh, *smoothing) : spectral_filter(mesh, *spectral);
  mesh.normals.resize(0, 3);  // the input's normals no longer fit the moved surface
  write_mesh_file(mesh, *out);
  std::fprintf(stderr, "wrote %s (%d vertices, %d faces)\n", out->c_str(), mesh.vertex_count(),
               mesh.face_count());
  return 0;
}

}  // namespace lapmesh::commands
