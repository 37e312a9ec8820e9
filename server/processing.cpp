#include "server/processing.h"

#include <set>

#include "core/filters.h"
#include "core/smoothing.h"
#include "server/api_error.h"
#include "server/request_fields.h"

namespace lapmesh::server {
namespace {

using nlohmann::json;

void reject_unknown_fields(const json& body, const std::set<std::string>& known) {
  for (const auto& [key, value] : body.items())
    if (!known.count(key))
      throw ApiError(422, "invalid_parameter", "unknown field \"" + key + "\"");
}

template <class T>
T required(const std::optional<T>& value, const std::string& type, const char* name) {
  if (!value)
    throw ApiError(422, "invalid_parameter",
                   "a \"" + type + "\" filter needs \"" + name + "\"");
  return *value;
}

}  // namespace

Eigen::MatrixX3d filter_positions(Service& service, const std::string& id, const json& body) {
  reject_unknown_fields(body, {"type", "laplacian", "mass", "k", "frequencies", "gains", "t",
                               "iterations", "lambda", "mu"});
  const std::string type = string_field(body, "type", "");
  const LaplacianKind laplacian = laplacian_kind(string_field(body, "laplacian", "cotan"));
  const MassKind mass = mass_kind(string_field(body, "mass", "voronoi"));
  auto mesh = service.mesh(id);

  if (type == "laplacian_explicit" || type == "laplacian_implicit" || type == "taubin") {
    const SmoothingWeights weights =
        laplacian == LaplacianKind::graph ? SmoothingWeights::uniform : SmoothingWeights::cotan;
    const int iterations = int_field(body, "iterations").value_or(10);
    const double lambda = number_field(body, "lambda").value_or(0.5);
    if (type == "laplacian_explicit") return explicit_smoothing(*mesh, weights, lambda, iterations);
    if (type == "taubin")
      return taubin_smoothing(*mesh, weights, lambda, number_field(body, "mu").value_or(-0.53),
                              iterations);
    // For the implicit filter lambda is the time step t of (M + t L) x' = M x.
    return implicit_smoothing(*mesh, weights, lambda, iterations, mass);
  }
  if (type != "lowpass" && type != "bandreject" && type != "transfer" && type != "heat")
    throw ApiError(422, "invalid_parameter",
                   "\"type\" must be one of lowpass, bandreject, transfer, heat, "
                   "laplacian_explicit, laplacian_implicit, taubin; got \"" + type + "\"");

  auto spectrum = service.spectrum(id, laplacian, mass);
  const std::string spectra_url = "/api/meshes/" + id + "/spectra";
  if (!spectrum)
    throw ApiError(409, "spectrum_required",
                   "a " + type + " filter needs the " + operator_name(laplacian, mass) +
                       " spectrum of this mesh: POST " + spectra_url +
                       " first, then retry when its job is done");
  const Eigenbasis& basis = spectrum->basis;
  if (type == "lowpass") {
    const int keep = required(int_field(body, "k"), type, "k");
    if (keep > basis.size())
      throw ApiError(409, "spectrum_required",
                     "lowpass k = " + std::to_string(keep) + " needs " + std::to_string(keep) +
                         " eigenpairs but " + std::to_string(basis.size()) +
                         " are computed: POST " + spectra_url + " with a larger k");
    if (keep < 1) throw ApiError(422, "invalid_parameter", "lowpass k must be at least 1");
    return lowpass_filter(basis, spectrum->coefficients, keep);
  }
  Eigen::VectorXd gains;
  if (type == "bandreject") {
    gains = bandreject_gains(basis.size(), required(int_array_field(body, "frequencies"), type, "frequencies"));
  } else if (type == "transfer") {
    const std::vector<double> given = required(number_array_field(body, "gains"), type, "gains");
    if (static_cast<int>(given.size()) > basis.size())
      throw ApiError(422, "invalid_parameter",
                     std::to_string(given.size()) + " gains given but the spectrum has " +
                         std::to_string(basis.size()) + " eigenvalues");
    gains = Eigen::Map<const Eigen::VectorXd>(given.data(), static_cast<Eigen::Index>(given.size()));
  } else {
    gains = heat_gains(basis.eigenvalues, required(number_field(body, "t"), type, "t"));
  }
  return transfer_filter(basis, mesh->positions, spectrum->coefficients, gains);
}

}  // namespace lapmesh::server
