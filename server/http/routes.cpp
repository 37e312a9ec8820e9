// The route table, top to bottom as proto/openapi.yaml lists the paths. Each route reads its
// inputs (a spec through parse_spec), asks the service and encodes the answer (encode.h); what
// every route needs (the body read, a work slot, errors, timing, metrics) is the router's and
// the hooks' (router.h, hooks.h).
#include "server/http/routes.h"

#include <bit>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "lapmesh/colormap.h"
#include "lapmesh/io/matrix_market.h"
#include "lapmesh/io/write_mesh.h"
#include "requests/fields.h"
#include "requests/requests.h"
#include "requests/version.h"
#include "server/api_error.h"
#include "server/http/encode.h"
#include "server/http/framing.h"
#include "server/http/hooks.h"
#include "server/http/router.h"
#include "server/http/static_files.h"
#include "server/processing.h"

namespace lapmesh::server::http {
namespace {

using nlohmann::json;

// The prologue of every route that takes a JSON spec for mesh {id}: the bounds it is parsed
// against (a 404 for an unknown id first), the body as an object, its fields, the spec.
template <class Spec>
Spec parse_spec(Service& service, const Request& req,
                Spec (*parse)(requests::Fields&, const requests::Limits&)) {
  const requests::Limits limits = request_limits(service, req.matches[1]);
  const json body = body_object(req);
  requests::JsonFields fields(body);
  return parse(fields, limits);
}

// The body of a request that may start from given positions (filter, edit): a JSON object, or a
// multipart form of two parts, "request" (that object) and "positions" (float32, the start
// positions). The form's positions part, if any, stays in `req`.
struct StartBody {
  json object;
  const std::string* positions = nullptr;
};
StartBody start_body(const Request& req) {
  if (!req.is_multipart_form_data()) return {body_object(req)};
  for (const auto& [name, part] : req.files)
    if ((name != "request" && name != "positions") || req.files.count(name) > 1)
      throw ApiError(api_errors::invalid_request,
                     std::string("the multipart form has ") +
                         (req.files.count(name) > 1 ? "more than one part \"" : "a part \"") +
                         name.substr(0, 40) +
                         "\": it takes one \"request\" (the JSON fields) and at most one "
                         "\"positions\" (float32)");
  if (!req.has_file("request"))
    throw ApiError(api_errors::invalid_request,
                   "the multipart form has no \"request\" part (the JSON fields)");
  StartBody body{
      json_object(req.files.find("request")->second.content, "the form's \"request\" part")};
  if (req.has_file("positions")) body.positions = &req.files.find("positions")->second.content;
  return body;
}

// GET /api/meshes pages: `limit` meshes (default 100, at most 1000) after `cursor`, which is
// opaque to clients: the last mesh's upload time (the bits of the double) and id, in hex. A
// position rather than an index, so pages stay consistent while meshes come and go.
constexpr int kDefaultPage = 100, kMaxPage = 1000;

std::string list_cursor(const StoredMesh& mesh) {
  char bits[17];
  std::snprintf(bits, sizeof bits, "%016llx",
                static_cast<unsigned long long>(std::bit_cast<std::uint64_t>(mesh.created)));
  return bits + mesh.id;
}

// The position a cursor names in listing order: (upload time, id); before the first without one.
std::pair<double, std::string> cursor_position(const std::string& cursor) {
  if (cursor.empty()) return {-std::numeric_limits<double>::infinity(), std::string()};
  unsigned long long bits = 0;
  auto [end, ec] = std::from_chars(
      cursor.data(), cursor.data() + std::min<std::size_t>(16, cursor.size()), bits, 16);
  if (cursor.size() != 48 || ec != std::errc() || end != cursor.data() + 16 ||
      !is_valid_id(std::string_view(cursor).substr(16)))
    throw ApiError(api_errors::invalid_parameter,
                   "cursor must be a next_cursor of an earlier answer, got '" + cursor + "'");
  return {std::bit_cast<double>(static_cast<std::uint64_t>(bits)), cursor.substr(16)};
}

// The operator named by /operators/{laplacian} or /spectra/{laplacian} and ?mass= of mesh {id}
// (a 404 for an unknown mesh before a 422 for an unknown name).
std::pair<LaplacianKind, MassKind> operator_of(Service& service, const Request& req) {
  service.info(req.matches[1]);
  return {parse_laplacian_kind(req.matches[2].str()),
          parse_mass_kind(req.has_param("mass") ? req.get_param_value("mass") : "voronoi")};
}

// The spectrum named by /spectra/{laplacian}, ?mass= and ?basis_precision= (float64 when absent).
std::shared_ptr<const Spectrum> find_spectrum(Service& service, const Request& req) {
  const std::string id = req.matches[1];
  const auto [laplacian, mass] = operator_of(service, req);
  const BasisPrecision precision =
      req.has_param("basis_precision")
          ? requests::parse_basis_precision(req.get_param_value("basis_precision"),
                                            "query parameter basis_precision")
          : BasisPrecision::float64;
  auto spectrum = service.spectrum(id, laplacian, mass, precision);
  if (!spectrum)
    throw ApiError(api_errors::not_computed,
                   "no " + operator_name(laplacian, mass) + " spectrum" +
                       requests::precision_note(precision) + " is computed for mesh " + id +
                       "; POST /api/meshes/" + id + "/spectra to start one");
  return spectrum;
}

int eigenvector_index(const Request& req, const Spectrum& spectrum) {
  const std::string text = req.matches[3];
  int i = -1;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), i);
  if (ec != std::errc() || end != text.data() + text.size() || i < 0)
    throw ApiError(api_errors::invalid_parameter,
                   "eigenvector index must be a non-negative integer");
  if (i >= spectrum.basis.size())
    throw ApiError(api_errors::not_found, "eigenvector " + text + " is beyond the computed k = " +
                                              std::to_string(spectrum.basis.size()));
  return i;
}

JobSnapshot find_job(Service& service, const Request& req) {
  auto job = service.jobs().find(req.matches[1]);
  if (!job) throw ApiError(api_errors::not_found, "no job with id '" + req.matches[1].str() + "'");
  return *job;
}

void upload_mesh(Service& service, const Request& req, Response& res) {
  std::string name = req.get_param_value("name");
  std::string weld = req.has_param("weld") ? req.get_param_value("weld") : "exact";
  std::string_view bytes = req.body;
  if (req.is_multipart_form_data()) {
    if (!req.has_file("file"))
      throw ApiError(api_errors::invalid_request, "the multipart form has no \"file\" field");
    const auto& file = req.files.find("file")->second;
    bytes = file.content;
    if (name.empty()) name = file.filename;
    if (req.has_file("weld") && !req.has_param("weld"))
      weld = req.files.find("weld")->second.content;
  }
  if (bytes.empty()) throw ApiError(api_errors::invalid_mesh, "the upload is empty");
  if (name.size() > kMaxNameBytes)
    throw ApiError(api_errors::invalid_parameter,
                   "name is longer than " + std::to_string(kMaxNameBytes) + " bytes");
  const Service::Upload upload = service.upload(bytes, name, requests::parse_weld(weld, "weld"));
  res.set_header("Location", "/api/meshes/" + upload.mesh.id);
  send_json(res, upload.created ? 201 : 200, mesh_json(upload.mesh));
}

void list_meshes(Service& service, const Request& req, Response& res) {
  const int limit = query_int(req, "limit", kDefaultPage, 1, kMaxPage);
  // One more than the page: whether a next page exists.
  const std::vector<StoredMesh> page = service.list(cursor_position(req.get_param_value("cursor")),
                                                    static_cast<std::size_t>(limit) + 1);
  json meshes = json::array(), next = nullptr;
  for (const StoredMesh& mesh : page) {
    if (static_cast<int>(meshes.size()) == limit) {
      next = list_cursor(page[meshes.size() - 1]);
      break;
    }
    meshes.push_back(mesh_json(mesh));
  }
  send_json(res, 200, {{"meshes", meshes}, {"next_cursor", next}});
}

// "keep": the answer's positions held (rounded to float32, keep_result) and named by X-Result-Id
// for a later request's "base"; an answer out of range is refused before it is held. Answers the
// held positions, which the answer is sent from.
std::shared_ptr<const Eigen::MatrixX3d> keep_answer(Service& service, const std::string& id,
                                                    Eigen::MatrixX3d positions, Response& res) {
  check_answer_range(positions);
  KeptResult kept = keep_result(service, id, std::move(positions));
  res.set_header("X-Result-Id", kept.id);
  return std::move(kept.positions);
}

void edit(Service& service, const Request& req, Response& res) {
  const std::string id = req.matches[1];
  const requests::Limits limits = request_limits(service, id);  // a 404 before the body
  const StartBody body = start_body(req);
  const EditRequest spec = parse_edit_request(body.object, limits, body.positions);
  const bool wants_rows =
      accepts(req, "application/json") || accepts(req, "application/octet-stream");
  if (spec.roi_answer && !wants_rows)
    throw ApiError(api_errors::invalid_parameter,
                   "\"answer\": \"roi\" gives positions only: send Accept: application/json or "
                   "application/octet-stream (a GLB holds the whole mesh)");
  check_encoding(req, spec.encoding);
  EditResult edit = edit_positions(service, id, spec);
  const auto kept =
      spec.start.keep ? keep_answer(service, id, std::move(edit.positions), res) : nullptr;
  const Eigen::MatrixX3d& positions = kept ? *kept : edit.positions;
  res.set_header("X-Factorization", edit.reused_factorization ? "reused" : "computed");
  res.set_header("X-ROI-Count", std::to_string(edit.roi.size()));
  if (!spec.roi_answer)
    return send_positions(req, res, *service.mesh(id), positions, spec.encoding);
  // Only the ROI's rows, in ascending id order: what a drag needs to update its copy.
  Eigen::MatrixX3d rows(static_cast<Eigen::Index>(edit.roi.size()), 3);
  for (std::size_t i = 0; i < edit.roi.size(); ++i)
    rows.row(static_cast<Eigen::Index>(i)) = positions.row(edit.roi[i]);
  check_answer_range(rows);
  if (accepts(req, "application/json"))
    send_json(res, 200, {{"vertices", edit.roi}, {"positions", json_rows(rows)}});
  else
    send_float32(res, rows);
}

}  // namespace

void install_routes(net::HttpServer& http, Service& service, Metrics& metrics,
                    const HttpOptions& options) {
  auto router = std::make_shared<Router>(http, metrics, service.options().max_upload_bytes,
                                         service.body_memory());
  Router& r = *router;
  Service& s = service;
  using Cost = Router::Cost;

  r.get(
      "/api",
      [router](const Request&, Response& res) {
        json routes = json::array();
        for (const Route& route : router->routes())
          routes.push_back({{"method", route.method}, {"path", route.path}});
        send_json(res, 200, {{"routes", routes}});
      },
      Cost::cheap);
  r.get(
      "/api/health",
      [](const Request&, Response& res) {
        send_json(res, 200, {{"status", "ok"}, {"version", kVersion}});
      },
      Cost::cheap);
  r.get(
      "/api/openapi.yaml",
      [](const Request&, Response& res) { res.set_content(openapi_yaml(), "application/yaml"); },
      Cost::cheap);

  // ---- meshes ----
  r.post("/api/meshes", [&s](const Request& req, Response& res) { upload_mesh(s, req, res); });
  r.get("/api/meshes", [&s](const Request& req, Response& res) { list_meshes(s, req, res); });
  r.get("/api/meshes/{id}", [&s](const Request& req, Response& res) {
    send_json(res, 200, mesh_json(s.info(req.matches[1])));
  });
  r.del("/api/meshes/{id}", [&s](const Request& req, Response& res) {
    s.remove(req.matches[1]);
    res.status = 204;
  });
  r.get("/api/meshes/{id}/mesh.glb",
        [&s](const Request& req, Response& res) { send_glb(req, res, *s.mesh(req.matches[1])); });
  r.get("/api/meshes/{id}/mesh.obj", [&s](const Request& req, Response& res) {
    res.set_content(write_mesh(*s.mesh(req.matches[1]), MeshFormat::obj), "model/obj");
  });

  // ---- operators ----
  r.get("/api/meshes/{id}/operators/{laplacian}/laplacian.mtx",
        [&s](const Request& req, Response& res) {
          const auto [laplacian, mass] = operator_of(s, req);
          const auto ops = s.operators(req.matches[1], laplacian, mass);
          res.set_content(write_matrix_market(ops->laplacian), "text/plain");
        });
  r.get("/api/meshes/{id}/operators/{laplacian}/mass.mtx", [&s](const Request& req, Response& res) {
    const auto [laplacian, mass] = operator_of(s, req);
    const auto ops = s.operators(req.matches[1], laplacian, mass);
    res.set_content(write_matrix_market(diagonal_matrix(ops->mass)), "text/plain");
  });

  // ---- spectra and jobs ----
  r.post("/api/meshes/{id}/spectra", [&s](const Request& req, Response& res) {
    const auto spec = parse_spec(s, req, requests::parse_spectrum);
    auto outcome = s.request_spectrum(req.matches[1], spec);
    if (auto* cached = std::get_if<std::shared_ptr<const Spectrum>>(&outcome))
      return send_json(res, 200, spectrum_json(**cached));
    const JobSnapshot& job = std::get<JobSnapshot>(outcome);
    res.set_header("Location", "/api/jobs/" + job.id);
    send_json(res, 202, {{"job", job_json(job)}});
  });
  r.get("/api/meshes/{id}/spectra/{laplacian}", [&s](const Request& req, Response& res) {
    send_json(res, 200, spectrum_json(*find_spectrum(s, req)));
  });
  r.get("/api/meshes/{id}/spectra/{laplacian}/eigenvectors/{i}", [&s](const Request& req,
                                                                      Response& res) {
    const auto spectrum = find_spectrum(s, req);
    const Eigen::VectorXd values = spectrum->basis.vector(eigenvector_index(req, *spectrum));
    if (accepts(req, "application/octet-stream")) return send_float32(res, values);
    send_json(res, 200,
              {{"values", std::vector<double>(values.data(), values.data() + values.size())}});
  });
  r.get("/api/meshes/{id}/spectra/{laplacian}/eigenvectors/{i}.glb", [&s](const Request& req,
                                                                          Response& res) {
    const auto spectrum = find_spectrum(s, req);
    Mesh coloured = *s.mesh(req.matches[1]);
    coloured.layout = nullptr;  // the eigenvector's colours, not the input's attributes
    coloured.colors = eigenvector_colors(spectrum->basis, eigenvector_index(req, *spectrum)).colors;
    send_glb(req, res, std::move(coloured));
  });
  r.get("/api/jobs/{id}", [&s](const Request& req, Response& res) {
    send_json(res, 200, job_json(find_job(s, req)));
  });
  r.del("/api/jobs/{id}", [&s](const Request& req, Response& res) {
    if (!s.jobs().cancel(req.matches[1]))
      throw ApiError(api_errors::not_found, "no job with id '" + req.matches[1].str() + "'");
    send_json(res, 200, job_json(find_job(s, req)));
  });

  // ---- processing ----
  r.post("/api/meshes/{id}/filter", [&s](const Request& req, Response& res) {
    const std::string id = req.matches[1];
    const requests::Limits limits = request_limits(s, id);  // a 404 before the body
    const StartBody body = start_body(req);
    const FilterRequest filter = parse_filter_request(body.object, limits, body.positions);
    check_encoding(req, filter.encoding);
    Eigen::MatrixX3d positions = filter_positions(s, id, filter);
    if (!filter.start.keep)
      return send_positions(req, res, *s.mesh(id), positions, filter.encoding);
    send_positions(req, res, *s.mesh(id), *keep_answer(s, id, std::move(positions), res),
                   filter.encoding);
  });
  r.post("/api/meshes/{id}/edit", [&s](const Request& req, Response& res) { edit(s, req, res); });
  r.post("/api/meshes/{id}/roi", [&s](const Request& req, Response& res) {
    const auto roi = roi_vertices(s, req.matches[1], parse_spec(s, req, requests::parse_roi));
    res.set_header("X-ROI-Count", std::to_string(roi->size()));
    if (accepts(req, "application/octet-stream")) return send_uint32(res, *roi);
    send_json(res, 200, {{"vertices", *roi}, {"count", roi->size()}});
  });

  r.get(
      "/metrics",
      [&s, &metrics](const Request&, Response& res) {
        res.set_content(
            metrics.render(
                s.cache().stats(), s.jobs().counts(),
                {s.memory().reserved(MemoryBudget::Use::job),
                 s.memory().reserved(MemoryBudget::Use::upload), s.options().job_memory_bytes,
                 s.small_upload_memory().reserved(), s.small_upload_memory().limit(),
                 s.body_memory().reserved(), s.body_memory().limit(), s.jobs().table_bytes(),
                 s.store().index_bytes(), s.store().index_limit()}),
            "text/plain; version=0.0.4");
      },
      Cost::cheap);

  // What a monitor probes is answered on threads of its own (net/http_server.h), so that it is
  // answered while every other thread is held by requests waiting for a slot or a client.
  http.reserve_threads_for({"/api/health", "/metrics"});
  install_hooks(http, router, metrics, {options.token, service.options().max_upload_bytes});
  mount_static_files(http, options);
}

}  // namespace lapmesh::server::http
