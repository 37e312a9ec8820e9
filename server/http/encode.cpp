#include "server/http/encode.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "lapmesh/io/write_mesh.h"
#include "lapmesh/memory.h"
#include "lapmesh/normals.h"
#include "requests/json_encode.h"
#include "server/api_error.h"
#include "server/http/framing.h"

namespace lapmesh::server::http {

using nlohmann::json;

// Raw answers are little-endian: the only byte order this server is built for.
static_assert(std::endian::native == std::endian::little);

void send_json(Response& res, int status, const json& body) {
  res.status = status;
  // Strings are meant to be UTF-8 already (send_error escapes messages); replacing whatever is
  // not keeps a stray byte from turning an answer into an exception.
  set_body(res, body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void set_body(Response& res, std::string&& body, const char* type) {
  res.set_content("", 0, type);
  res.body = std::move(body);
}

bool accepts(const Request& req, const char* type) {
  return req.get_header_value("Accept").find(type) != std::string::npos;
}

namespace {

// A zeroed body of `size` bytes, on huge pages before its first touch (lapmesh/memory.h): a large
// answer is written once into fresh memory, whose first touch of small pages costs more than the
// writing.
std::string fresh_body(std::size_t size) {
  std::string bytes;
  bytes.reserve(size);
  advise_huge_pages(bytes.data(), size);
  bytes.resize(size);
  return bytes;
}

}  // namespace

void send_float32(Response& res, const Eigen::Ref<const Eigen::MatrixXd>& values) {
  std::string bytes = fresh_body(sizeof(float) * static_cast<std::size_t>(values.size()));
  float* out = reinterpret_cast<float*>(bytes.data());
  for (Eigen::Index i = 0; i < values.rows(); ++i)
    for (Eigen::Index j = 0; j < values.cols(); ++j) *out++ = static_cast<float>(values(i, j));
  set_body(res, std::move(bytes), "application/octet-stream");
}

void send_uint32(Response& res, const std::vector<int>& ids) {
  std::string bytes(sizeof(std::uint32_t) * ids.size(), '\0');
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const auto v = static_cast<std::uint32_t>(ids[i]);
    std::memcpy(bytes.data() + sizeof v * i, &v, sizeof v);
  }
  set_body(res, std::move(bytes), "application/octet-stream");
}

void send_glb(const Request& req, Response& res, Mesh mesh) {
  mesh.normals = vertex_normals(mesh.positions, mesh.triangles);
  WriteOptions options;
  options.draco = query_flag(req, "draco");
  options.position_bits = query_int(req, "qp", options.position_bits, 8, 30);
  set_body(res, write_mesh(mesh, MeshFormat::glb, options), "model/gltf-binary");
}

// In-range parameters can still overflow (a stretch rate of 1e300, a handle at 1e308), and a
// result beyond what an upload may hold is beyond float32 and GLB too (or would be a 200 with
// infinities there).
void check_answer_range(const Eigen::MatrixX3d& positions) {
  // One pass that every answer within range passes at once (NaN fails the comparison too); the
  // message's details only for one that does not.
  const double* p = positions.data();
  bool within = true;
  for (Eigen::Index i = 0; i < positions.size(); ++i) within &= std::abs(p[i]) <= kMaxCoordinate;
  if (within) return;
  if (!positions.allFinite())
    throw ApiError(api_errors::invalid_parameter,
                   "the result is not finite: the parameters move vertices beyond the range of "
                   "double precision; use smaller values");
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", positions.cwiseAbs().maxCoeff());
  throw ApiError(api_errors::invalid_parameter,
                 std::string("the result has a coordinate of ") + text +
                     ", beyond ±1e15 (the range an upload may have): the parameters move "
                     "vertices too far; use smaller values");
}

json json_rows(const Eigen::MatrixX3d& positions) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < positions.rows(); ++i)
    rows.push_back({positions(i, 0), positions(i, 1), positions(i, 2)});
  return rows;
}

void check_encoding(const Request& req, requests::PositionsEncoding encoding) {
  if (encoding != requests::PositionsEncoding::float32 &&
      (accepts(req, "application/json") || !accepts(req, "application/octet-stream")))
    throw ApiError(
        api_errors::invalid_parameter,
        "\"encoding\" other than \"float32\" is for raw answers: send Accept: "
        "application/octet-stream (JSON and GLB answers carry the positions as they are)");
}

namespace {

// The octahedral map of unit vector n (x, y in [-1, 1]) as two int8 (times 127, rounded).
void octahedral(double x, double y, double z, std::int8_t* out) {
  const double l1 = std::abs(x) + std::abs(y) + std::abs(z);
  double u = x / l1, v = y / l1;
  if (z < 0) {
    const double fu = (1 - std::abs(v)) * (u >= 0 ? 1 : -1);
    v = (1 - std::abs(u)) * (v >= 0 ? 1 : -1);
    u = fu;
  }
  out[0] = static_cast<std::int8_t>(std::lround(std::clamp(u, -1.0, 1.0) * 127));
  out[1] = static_cast<std::int8_t>(std::lround(std::clamp(v, -1.0, 1.0) * 127));
}

}  // namespace

void send_quantized(Response& res, const Eigen::MatrixX3d& positions,
                    const Eigen::MatrixX3i* triangles) {
  const Eigen::Index n = positions.rows();
  const std::size_t header = 6 * sizeof(double);
  const std::size_t position_bytes = 3 * sizeof(std::uint16_t) * static_cast<std::size_t>(n);
  std::string bytes =
      fresh_body(header + position_bytes + (triangles ? 2 * static_cast<std::size_t>(n) : 0));
  double box[6] = {0, 0, 0, 0, 0, 0};
  double scale[3] = {0, 0, 0};
  if (n > 0)
    for (int c = 0; c < 3; ++c) {
      const double low = positions.col(c).minCoeff(), high = positions.col(c).maxCoeff();
      box[c] = low;
      box[3 + c] = (high - low) / 65535.0;
      scale[c] = high > low ? 65535.0 / (high - low) : 0.0;
    }
  std::memcpy(bytes.data(), box, header);
  auto* q = reinterpret_cast<std::uint16_t*>(bytes.data() + header);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c)
      *q++ = static_cast<std::uint16_t>(
          std::min(65535.0, (positions(i, c) - box[c]) * scale[c] + 0.5));  // >= 0: rounded
  if (triangles) {
    const Eigen::MatrixX3d normals = vertex_normals(positions, *triangles);
    auto* out = reinterpret_cast<std::int8_t*>(bytes.data() + header + position_bytes);
    for (Eigen::Index i = 0; i < n; ++i, out += 2)
      octahedral(normals(i, 0), normals(i, 1), normals(i, 2), out);
  }
  set_body(res, std::move(bytes), "application/octet-stream");
}

void send_positions(const Request& req, Response& res, const Mesh& base,
                    const Eigen::MatrixX3d& positions, requests::PositionsEncoding encoding) {
  check_answer_range(positions);
  check_encoding(req, encoding);
  if (encoding != requests::PositionsEncoding::float32) {
    send_quantized(
        res, positions,
        encoding == requests::PositionsEncoding::quantized_normals ? &base.triangles : nullptr);
  } else if (accepts(req, "application/json")) {
    send_json(res, 200, {{"positions", json_rows(positions)}});
  } else if (accepts(req, "application/octet-stream")) {
    send_float32(res, positions);
  } else {
    Mesh moved = base;
    moved.positions = positions;
    send_glb(req, res, std::move(moved));
  }
}

json mesh_json(const StoredMesh& mesh) {
  json body = to_json(mesh.report);
  body["id"] = mesh.id;
  body["name"] = mesh.name;
  body["format"] = mesh.format;
  body["bytes"] = mesh.bytes;
  body["weld"] = mesh.weld;
  body["url"] = "/api/meshes/" + mesh.id;
  return body;
}

json job_json(const JobSnapshot& job) {
  return {{"id", job.id},
          {"state", to_string(job.state)},
          {"progress", job.progress},
          {"pairs", job.pairs},
          {"message", job.message},
          {"result_url", job.result_url},
          {"url", "/api/jobs/" + job.id}};
}

json spectrum_json(const Spectrum& spectrum) {
  const Eigenbasis& basis = spectrum.basis;
  json body = {{"laplacian", to_string(basis.laplacian)},
               {"k", basis.size()},
               {"eigenvalues", std::vector<double>(basis.eigenvalues.data(),
                                                   basis.eigenvalues.data() + basis.size())},
               {"computed_seconds", spectrum.computed_seconds},
               {"complete", spectrum.complete},
               {"persisted", spectrum.persisted},
               {"requested_k", spectrum.requested_k}};
  body["mass"] = basis.laplacian == LaplacianKind::graph ? "none" : to_string(basis.mass_kind);
  body["basis_precision"] = requests::to_string(basis.precision());
  return body;
}

}  // namespace lapmesh::server::http
