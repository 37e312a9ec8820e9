#pragma once
// The filter and edit requests: read the JSON body, fetch what the service caches, call core.
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "server/service.h"

namespace lapmesh::server {

// New positions (cleaned vertex order) for POST /api/meshes/{id}/filter. Spectral filters need a
// computed spectrum with enough eigenpairs (409 otherwise); classical smoothing does not.
Eigen::MatrixX3d filter_positions(Service& service, const std::string& id,
                                  const nlohmann::json& body);

}  // namespace lapmesh::server
