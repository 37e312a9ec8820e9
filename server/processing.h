#pragma once
// The filter and edit requests: read the JSON body, fetch what the service caches, call core.
#include <string>
#include <vector>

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
// ARAP solves start from the rest state unless the request names a "drag": then they continue
// from that drag's previous frame (same session), so an answer depends only on its request and
// the drag's own earlier frames, never on other clients.
struct EditResult {
  Eigen::MatrixX3d positions;   // every vertex
  std::vector<int> roi;         // the edit's ROI, ascending ids without repeats
  bool roi_answer = false;      // "answer": "roi": the client wants only the ROI's rows
  bool reused_factorization = false;
};
EditResult edit_positions(Service& service, const std::string& id, const nlohmann::json& body);

// The ROI of POST /api/meshes/{id}/roi, {"center": v, "radius": r}: the same vertices an edit
// with that "roi" moves (vertices_within_distance), ascending.
std::vector<int> roi_vertices(Service& service, const std::string& id, const nlohmann::json& body);

}  // namespace lapmesh::server
