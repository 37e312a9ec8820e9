#include <cstdio>
#include <optional>
#include <string>

#include "core/error.h"
#include "core/io/write_mesh.h"
#include "core/mass.h"
#include "core/smoothing.h"
#include "server/commands.h"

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
    case SmoothingMethod::implicit_solves: {
      // t is dimensionless with uniform weights but an area with cotan weights (M is the
      // lumped mass), so the cotan default scales with the surface.
      const double t = request.t.value_or(
          request.weights == SmoothingWeights::uniform
              ? 1.0
              : 1e-3 * surface_area(mesh.positions, mesh.triangles));
      return implicit_smoothing(mesh, request.weights, t, request.iterations, request.mass);
    }
  }
  throw ParameterError("unknown smoothing method");
}

}  // namespace

int filter(cli::Args& args) {
  const auto out = args.option("--out");
  if (!out) throw ParameterError("--out OUT is required");
  const auto method = args.option("--smooth");
  if (!method) throw ParameterError("choose a filter: --smooth explicit|implicit|taubin");
  const SmoothingRequest request = parse_smoothing(args, *method);
  const std::string path = args.positionals({"MESH"})[0];
  Mesh mesh = cli::load_mesh(path).mesh;

  mesh.positions = smooth(mesh, request);
  mesh.normals.resize(0, 3);  // the input's normals no longer fit the moved surface
  write_mesh_file(mesh, *out);
  std::fprintf(stderr, "wrote %s (%d vertices, %d faces)\n", out->c_str(), mesh.vertex_count(),
               mesh.face_count());
  return 0;
}

}  // namespace lapmesh::commands
