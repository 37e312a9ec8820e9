#pragma once
// The filter and edit requests on the service's state: a parsed spec (requests/requests.h) applied
// to the stored mesh with what the service caches (spectra, editing sessions).
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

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
// computed spectrum with enough eigenpairs (409 otherwise); classical smoothing does not, and
// runs under the service's time limit (503).
Eigen::MatrixX3d filter_positions(Service& service, const std::string& id,
                                  const requests::FilterSpec& spec);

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
EditResult edit_positions(Service& service, const std::string& id, const requests::EditSpec& spec);

}  // namespace lapmesh::server
