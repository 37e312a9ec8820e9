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

// New positions for POST /api/meshes/{id}/edit. The editing session (its factorisation) is cached
// per mesh, Laplacian, ROI, anchors and handle vertices, so dragging a handle costs one solve.
struct EditResult {
  Eigen::MatrixX3d positions;
  bool reused_factorization = false;
};
EditResult edit_positions(Service& service, const std::string& id, const nlohmann::json& body);

}  // namespace lapmesh::server
