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

// The shape a filter or an edit starts from, as a request names it: positions sent
// (requests::parse_positions: the JSON body's "positions", or `float32_part`, a multipart form's
// "positions" part, little-endian float32), a result the service holds (requests::parse_base),
// or neither (the stored mesh's own); 422 for two of them or for malformed positions. "keep":
// whether the answer's positions are to be held as a result a later request can name.
struct StartShape {
  std::optional<Eigen::MatrixX3d> positions;
  std::optional<std::string> base;
  bool keep = false;
};
StartShape parse_start(requests::JsonFields& fields, const requests::Limits& limits,
                       const std::string* float32_part);

// The positions of result `base` of mesh `id` (held by keep_result); 409 base_unavailable, saying
// to send the positions instead, once it is evicted or was never answered.
std::shared_ptr<const Eigen::MatrixX3d> held_result(Service& service, const std::string& id,
                                                    const std::string& base);
// Holds `positions` (an answer of mesh `id`, rounded here to float32 as the octet-stream and GLB
// answers carry them, so that naming it as a base and sending those positions start alike) in the
// service's cache, charged its bytes and evicted like any cached value; answers its id
// (content_id of the rounded doubles: the same as an edit session's digest of those positions) and
// the rounded positions as held (moved there, not copied: the answer is sent from them).
struct KeptResult {
  std::string id;
  std::shared_ptr<const Eigen::MatrixX3d> positions;
};
KeptResult keep_result(Service& service, const std::string& id, Eigen::MatrixX3d positions);

// A filter request of the HTTP API: the request layer's filter and the shape it starts from.
struct FilterRequest {
  requests::FilterSpec spec;
  StartShape start;
  requests::PositionsEncoding encoding = requests::PositionsEncoding::float32;  // "encoding"
};
// The filter request in an HTTP body (422 for a malformed one); `float32_part` as in
// parse_start.
FilterRequest parse_filter_request(const nlohmann::json& body, const requests::Limits& limits,
                                   const std::string* float32_part = nullptr);

// New positions (cleaned vertex order) for POST /api/meshes/{id}/filter, from the request's start
// positions or the stored mesh's. Spectral filters project those onto the cached basis of the
// stored mesh (its mass) and need a computed spectrum with at least requests::pairs_needed pairs
// (409 otherwise); classical smoothing runs on the mesh with those positions, without a spectrum,
// under the service's time limit (503).
Eigen::MatrixX3d filter_positions(Service& service, const std::string& id,
                                  const FilterRequest& request);

// An edit request of the HTTP API: the request layer's edit and what only HTTP has.
struct EditRequest {
  requests::EditSpec spec;
  bool roi_answer = false;  // "answer": "roi": only the ROI's rows in the answer
  requests::PositionsEncoding encoding = requests::PositionsEncoding::float32;  // "encoding"
  std::optional<std::string> drag;  // "drag": the drag a frame belongs to (ARAP)
  // The rest shape the edit starts from, and the digest of positions sent (session keys).
  StartShape start;
  std::string positions_digest;
};
// The edit request in an HTTP body: the request layer's fields and the ones above (422 for
// any malformed); `float32_part` as in parse_start.
EditRequest parse_edit_request(const nlohmann::json& body, const requests::Limits& limits,
                               const std::string* float32_part = nullptr);

// New positions for POST /api/meshes/{id}/edit. The editing session (its factorisation) is cached
// per mesh, start positions, Laplacian, ROI, anchors and handle vertices, so dragging a handle
// costs one solve. With start positions the edit is of the mesh with those positions (its rest
// shape, operators and stretch extents); an ROI ball is measured along the stored mesh's edges,
// as POST .../roi measures it, so that both name the same vertices.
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
