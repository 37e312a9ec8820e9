#pragma once
// The filter and edit requests on the service's state: a parsed spec (requests/requests.h) applied
// to the stored mesh with what the service caches (spectra, editing sessions).
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "requests/requests.h"
#include "server/service.h"

namespace lapmesh::server {

// The bounds a request for mesh `id` is parsed against (its vertex count, --max-k); 404 for an
// unknown id.
requests::Limits request_limits(Service& service, const std::string& id);

// The vertices of an ROI ball, ascending (POST /api/meshes/{id}/roi and a ball-shaped edit ROI).
// Cached per mesh, centre and radius: a drag sends the same ball with every frame, and finding it
// walks the whole mesh.
std::shared_ptr<const std::vector<int>> roi_vertices(Service& service, const std::string& id,
                                                     const requests::RoiBall& ball);

// New positions (cleaned vertex order) for POST /api/meshes/{id}/filter. Spectral filters need a
// computed spectrum with at least requests::pairs_needed pairs (409 otherwise); classical
// smoothing does not, and runs under the service's time limit (503).
Eigen::MatrixX3d filter_positions(Service& service, const std::string& id,
                                  const requests::FilterSpec& spec);

// An edit request of the HTTP API: the request layer's edit and what only HTTP has.
struct EditRequest {
  requests::EditSpec spec;
  bool roi_answer = false;          // "answer": "roi": only the ROI's rows in the answer
  std::optional<std::string> drag;  // "drag": the drag a frame belongs to (ARAP)
};
// The edit request in an HTTP body: the request layer's fields and the two above (422 for
// either malformed).
EditRequest parse_edit_request(const nlohmann::json& body, const requests::Limits& limits);

// New positions for POST /api/meshes/{id}/edit. The editing session (its factorisation) is cached
// per mesh, Laplacian, ROI, anchors and handle vertices, so dragging a handle costs one solve.
// ARAP solves start from the rest state unless the request names a "drag": then they continue
// from that drag's previous frame (same session), so an answer depends only on its request and
// the drag's own earlier frames, never on other clients.
struct EditResult {
  Eigen::MatrixX3d positions;  // every vertex
  std::vector<int> roi;        // the edit's ROI, ascending ids without repeats
  bool reused_factorization = false;
};
EditResult edit_positions(Service& service, const std::string& id, const EditRequest& request);

}  // namespace lapmesh::server
