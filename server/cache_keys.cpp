#include "server/cache_keys.h"

#include <algorithm>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "server/service.h"
#include "server/store.h"

namespace lapmesh::server::keys {

std::string mesh(const std::string& id) { return "mesh/" + id; }

std::string operators(const std::string& id, LaplacianKind laplacian, MassKind mass) {
  return "ops/" + id + "/" + operator_name(laplacian, mass);
}

std::string arap_weights(const std::string& id) { return "ops/" + id + "/arap"; }

std::string spectrum(const std::string& id, LaplacianKind laplacian, MassKind mass,
                     BasisPrecision precision) {
  return "spectrum/" + id + "/" + spectrum_name(laplacian, mass, precision);
}

std::string spectrum_job(const std::string& id, LaplacianKind laplacian, MassKind mass,
                         BasisPrecision precision, int k) {
  return spectrum(id, laplacian, mass, precision) + "/" + std::to_string(k);
}

std::string partial_spectrum(const std::string& id, LaplacianKind laplacian, MassKind mass,
                             BasisPrecision precision) {
  return id + "/" + spectrum_name(laplacian, mass, precision);
}

std::string roi_ball(const std::string& id, const requests::RoiBall& ball) {
  char radius[40];
  std::snprintf(radius, sizeof radius, "%a", ball.radius);
  return "edit/" + id + "/roi/" + std::to_string(ball.center) + "/" + radius;
}

std::string edit_session(const std::string& id, const std::string& solver,
                         const std::string& roi_digest, std::vector<int> anchors,
                         const std::vector<int>& handles) {
  std::sort(anchors.begin(), anchors.end());
  const nlohmann::json description = {
      {"roi", roi_digest}, {"anchors", anchors}, {"handles", handles}};
  return "edit/" + id + "/" + solver + "/" + content_id(description.dump());
}

std::string drag(const std::string& session, const std::string& name) {
  return session + "/drag/" + content_id(name);
}

std::string result(const std::string& id, const std::string& result) {
  return "result/" + id + "/" + result;
}

std::vector<std::string> prefixes_of(const std::string& id) {
  // "/" ends the id in every key but the mesh's, and ids have one length: no other mesh's
  // entries share a prefix.
  return {mesh(id), "ops/" + id, "spectrum/" + id, "edit/" + id, "result/" + id};
}

std::string jobs_prefix(const std::string& id) { return "spectrum/" + id + "/"; }

}  // namespace lapmesh::server::keys
