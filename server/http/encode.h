#pragma once
// The answer encoders: JSON bodies (meshes, jobs, spectra), raw little-endian float32 and
// uint32 rows, GLB, and positions in whichever of them the client accepts under the one answer
// rule for coordinates.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "lapmesh/mesh.h"
#include "requests/requests.h"
#include "server/net/httplib.h"
#include "server/service.h"

namespace lapmesh::server::http {

using Request = httplib::Request;
using Response = httplib::Response;

void send_json(Response& res, int status, const nlohmann::json& body);

// The answer's body (moved, where httplib's set_content would copy megabytes) and its type.
void set_body(Response& res, std::string&& body, const char* type);

// Whether the request's Accept names `type`.
bool accepts(const Request& req, const char* type);

// Row-major float32 (application/octet-stream). A Ref, so that n x 3 positions are read where they
// are rather than copied into a MatrixXd first.
void send_float32(Response& res, const Eigen::Ref<const Eigen::MatrixXd>& values);
// uint32 ids (application/octet-stream).
void send_uint32(Response& res, const std::vector<int>& ids);

// The mesh as GLB with normals of its current geometry, Draco-compressed when ?draco=1
// (positions quantised to ?qp= bits, default 14).
void send_glb(const Request& req, Response& res, Mesh mesh);

// The one answer rule for positions, whatever the format: a result that is not finite or has a
// coordinate beyond what an upload may hold (±1e15) is a 422, never a 200.
void check_answer_range(const Eigen::MatrixX3d& positions);

// Whether the client takes the answer `encoding` asks for: anything but "float32" is an
// octet-stream answer only (422 for a JSON or GLB Accept), refused before any work.
void check_encoding(const Request& req, requests::PositionsEncoding encoding);

// `positions` (checked) as JSON rows, raw float32 (or `encoding`'s compact form: send_quantized),
// or the mesh `base` moved there as GLB (the default), as the client accepts.
void send_positions(const Request& req, Response& res, const Mesh& base,
                    const Eigen::MatrixX3d& positions,
                    requests::PositionsEncoding encoding = requests::PositionsEncoding::float32);

// The "quantized" answer (application/octet-stream, little-endian): six float64, the bounding
// box's minimum x, y, z and the step per axis (extent / 65535; 0 for a flat axis), then per
// vertex three uint16 q with coordinate = minimum + q * step (rounded to nearest: within half a
// step). With `normals` (unit rows of `mesh`'s area-weighted normals at `positions`, for
// "quantized_normals") two int8 per vertex follow: the normal's octahedral map (x, y) times 127.
void send_quantized(Response& res, const Eigen::MatrixX3d& positions,
                    const Eigen::MatrixX3i* triangles);

// Rows of three numbers.
nlohmann::json json_rows(const Eigen::MatrixX3d& positions);

nlohmann::json mesh_json(const StoredMesh& mesh);
nlohmann::json job_json(const JobSnapshot& job);
nlohmann::json spectrum_json(const Spectrum& spectrum);

}  // namespace lapmesh::server::http
