#include "server/http_routes.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lapmesh/colormap.h"
#include "lapmesh/error.h"
#include "lapmesh/io/matrix_market.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/normals.h"
#include "requests/fields.h"
#include "requests/json_encode.h"
#include "requests/requests.h"
#include "requests/version.h"
#include "server/api_error.h"
#include "server/http_server.h"
#include "server/processing.h"
#include "server/request_fields.h"

namespace lapmesh::server {
namespace {

using nlohmann::json;
using Request = httplib::Request;
using Response = httplib::Response;

// ---- encoding helpers -----------------------------------------------------------------------

void send_json(Response& res, int status, const json& body) {
  res.status = status;
  // Strings are meant to be UTF-8 already (send_error escapes messages); replacing whatever is
  // not keeps a stray byte from turning an answer into an exception.
  res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

// Messages quote what the client sent (ids, parameters, tokens of an uploaded file): escaped,
// they stay readable and are always valid JSON.
void send_error(Response& res, int status, const std::string& code, const std::string& message) {
  send_json(res, status, {{"error", {{"code", code}, {"message", printable_utf8(message)}}}});
}

// The answer for an exception out of a handler, or out of httplib's routing. Anything not
// classified is a 500 that names no internals (messages of unexpected errors may hold paths);
// the message goes to stderr with the request. Never throws: it is the last net.
void send_exception(const Request& req, Response& res, std::exception_ptr error) noexcept {
  const auto internal = [&](const char* what) {
    std::fprintf(stderr, "lapmesh serve: internal error in %s %s: %s\n",
                 printable_utf8(req.method).c_str(), printable_utf8(req.path).c_str(),
                 printable_utf8(what).c_str());
    send_error(res, 500, "internal", "internal server error (the server's log has the details)");
  };
  try {
    try {
      std::rethrow_exception(error);
    } catch (const ApiError& e) {
      send_error(res, e.status(), e.code(), e.what());
    } catch (const InputError& e) {
      send_error(res, 400, "invalid_input", e.what());
    } catch (const ParameterError& e) {
      send_error(res, 422, "invalid_parameter", e.what());
    } catch (const SolverError& e) {
      send_error(res, 422, "solver_failed", e.what());
    } catch (const StorageFull& e) {
      std::fprintf(stderr, "lapmesh serve: %s %s: %s\n", printable_utf8(req.method).c_str(),
                   printable_utf8(req.path).c_str(), printable_utf8(e.what()).c_str());
      send_error(res, 507, "insufficient_storage",
                 "the server's disk is full: nothing was stored; try again when space is freed");
    } catch (const IoError& e) {
      std::fprintf(stderr, "lapmesh serve: %s %s: %s\n", printable_utf8(req.method).c_str(),
                   printable_utf8(req.path).c_str(), printable_utf8(e.what()).c_str());
      send_error(res, 500, "storage_error", "the server could not read or write its data");
    } catch (const json::exception& e) {
      send_error(res, 422, "invalid_parameter", e.what());
    } catch (const std::bad_alloc&) {
      send_error(res, 503, "out_of_memory", "the server ran out of memory for this request");
    } catch (const std::exception& e) {
      internal(e.what());
    } catch (...) {
      internal("an exception of unknown type");
    }
  } catch (...) {
    // Encoding the answer itself failed (out of memory): a fixed body, or none.
    res.status = 500;
    try {
      res.set_content(R"({"error":{"code":"internal","message":"internal server error"}})",
                      "application/json");
    } catch (...) {
    }
  }
}

json mesh_json(const StoredMesh& mesh) {
  json body = mesh.report;
  body["id"] = mesh.id;
  body["name"] = mesh.name;
  body["format"] = mesh.format;
  body["bytes"] = mesh.bytes;
  body["weld"] = mesh.weld;
  if (!body.contains("welded_vertices")) body["welded_vertices"] = 0;  // stored before welding
  body["url"] = "/api/meshes/" + mesh.id;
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
    throw ApiError(422, "invalid_parameter",
                   "cursor must be a next_cursor of an earlier answer, got '" + cursor + "'");
  return {std::bit_cast<double>(static_cast<std::uint64_t>(bits)), cursor.substr(16)};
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
  return body;
}

bool accepts(const Request& req, const char* type) {
  return req.get_header_value("Accept").find(type) != std::string::npos;
}

void send_float32(Response& res, const Eigen::MatrixXd& values) {
  // Row-major float32, little-endian (the only byte order this server is built for).
  static_assert(std::endian::native == std::endian::little);
  std::string bytes(sizeof(float) * values.size(), '\0');
  float* out = reinterpret_cast<float*>(bytes.data());
  for (Eigen::Index i = 0; i < values.rows(); ++i)
    for (Eigen::Index j = 0; j < values.cols(); ++j) *out++ = static_cast<float>(values(i, j));
  res.set_content(bytes, "application/octet-stream");
}

int query_int(const Request& req, const char* name, int fallback, int lo, int hi) {
  if (!req.has_param(name)) return fallback;
  const std::string text = req.get_param_value(name);
  int value = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || value < lo ||
      value > hi)
    throw ApiError(422, "invalid_parameter",
                   std::string("query parameter ") + name + " must be an integer in [" +
                       std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + text + "'");
  return value;
}

bool query_flag(const Request& req, const char* name) { return query_int(req, name, 0, 0, 1) == 1; }

// The mesh as GLB with normals of its current geometry, Draco-compressed when ?draco=1
// (positions quantised to ?qp= bits, default 14).
void send_glb(const Request& req, Response& res, Mesh mesh) {
  mesh.normals = vertex_normals(mesh.positions, mesh.triangles);
  WriteOptions options;
  options.draco = query_flag(req, "draco");
  options.position_bits = query_int(req, "qp", options.position_bits, 8, 30);
  res.set_content(write_mesh(mesh, MeshFormat::glb, options), "model/gltf-binary");
}

// The one answer rule for positions, whatever the format: in-range parameters can still overflow
// (a stretch rate of 1e300, a handle at 1e308), and a result beyond what an upload may hold is
// beyond float32 and GLB too (or would be a 200 with infinities there): a 422, never a 200.
void check_answer_range(const Eigen::MatrixX3d& positions) {
  if (!positions.allFinite())
    throw ApiError(422, "invalid_parameter",
                   "the result is not finite: the parameters move vertices beyond the range of "
                   "double precision; use smaller values");
  const double largest = positions.size() > 0 ? positions.cwiseAbs().maxCoeff() : 0.0;
  if (largest > kMaxCoordinate) {
    char text[32];
    std::snprintf(text, sizeof text, "%.6g", largest);
    throw ApiError(422, "invalid_parameter",
                   std::string("the result has a coordinate of ") + text +
                       ", beyond ±1e15 (the range an upload may have): the parameters move "
                       "vertices too far; use smaller values");
  }
}

// Positions in the answer format the client asked for: JSON, raw float32, or GLB (default).
void send_positions(const Request& req, Response& res, const Mesh& base,
                    const Eigen::MatrixX3d& positions) {
  check_answer_range(positions);
  if (accepts(req, "application/json")) {
    json rows = json::array();
    for (Eigen::Index i = 0; i < positions.rows(); ++i)
      rows.push_back({positions(i, 0), positions(i, 1), positions(i, 2)});
    send_json(res, 200, {{"positions", rows}});
  } else if (accepts(req, "application/octet-stream")) {
    send_float32(res, positions);
  } else {
    Mesh moved = base;
    moved.positions = positions;
    send_glb(req, res, std::move(moved));
  }
}

// When the pre-routing handler began with this thread's current request: the Server-Timing of
// answers made outside a route (401, 404, 405, and 400 for a request refused before routing).
thread_local std::chrono::steady_clock::time_point routing_started;

void set_server_timing(Response& res, double seconds) {
  char timing[64];
  std::snprintf(timing, sizeof timing, "handler;dur=%.3f", 1000.0 * seconds);
  res.set_header("Server-Timing", timing);
}

void set_server_timing(Response& res) {
  // A request refused before routing (an unreadable header) never set routing_started.
  const auto start = std::max(routing_started, HttpServer::request_started());
  set_server_timing(
      res, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
}

// ---- request parsing ------------------------------------------------------------------------

// JSON bodies are parameters, not data: parsed, they take many times their size in memory
// (docs/http-api.md, "Options and limits", has the figure), hence their own, smaller cap.
constexpr std::size_t kMaxJsonBody = std::size_t{16} << 20;

json body_object(const Request& req) {
  if (req.body.size() > kMaxJsonBody)
    throw ApiError(413, "too_large", "a JSON body may have at most 16 MiB");
  return parse_body_object(req.body);
}

// ---- routing --------------------------------------------------------------------------------

struct Route {
  std::string method, path;  // path as written in proto/openapi.yaml
};

using Handler = std::function<void(const Request&, Response&)>;

// A body must keep coming: after kBodyGraceSeconds it must average kMinBodyRate bytes/s. httplib
// bounds each read (3 s) but not the whole body, so without this a client sending a byte a second
// held its connection slot for as long as its Content-Length promised.
// The rate is also what keeps a large-body slot (http_server.h) held: 16 slow uploads just over
// a lower minimum (8 KiB/s) held all 16 for as long as their Content-Length promised.
constexpr double kBodyGraceSeconds = 5.0;
constexpr double kMinBodyRate = 16 * 1024.0;
// A body up to this is read without a large-body slot (http_server.h): the page's requests.
constexpr std::size_t kSmallBodyBytes = 64 * 1024;
// How long a request waits for a slot before it is a 503 (with Retry-After): waiting, it holds a
// thread, and requests that only send their header would otherwise pile up until every thread
// waits. A work slot is held at most --max-request-seconds (30 s by default) per request.
constexpr auto kBodySlotPatience = std::chrono::seconds(10);
constexpr auto kWorkSlotPatience = std::chrono::seconds(30);
constexpr const char* kRetryAfterSeconds = "5";

// The 503 for a request that found no slot of this kind in time.
ApiError server_busy(Response& res, const char* what) {
  res.set_header("Retry-After", kRetryAfterSeconds);
  return ApiError(503, "busy",
                  std::string("the server is busy: no slot for ") + what +
                      " came free in time; try again in " + kRetryAfterSeconds + " s");
}

// A form's parts beyond what an upload needs (its "file" and a few fields) are refused: each is
// a field kept in memory however small its content.
constexpr std::size_t kMaxFormParts = 64;

// A parameter of a header value ("name" of `form-data; name="file"`), its quotes removed.
std::string header_parameter(std::string_view value, std::string_view name) {
  for (std::size_t at = value.find(';'); at != std::string_view::npos;) {
    const std::size_t next = value.find(';', at + 1);
    std::string_view parameter = trim_whitespace(value.substr(at + 1, next - (at + 1)));
    at = next;
    const std::size_t equals = parameter.find('=');
    if (equals == std::string_view::npos ||
        !equals_ignoring_case(trim_whitespace(parameter.substr(0, equals)), name))
      continue;
    std::string_view text = trim_whitespace(parameter.substr(equals + 1));
    if (text.size() >= 2 && text.front() == '"' && text.back() == '"')
      text = text.substr(1, text.size() - 2);
    return std::string(text);
  }
  return {};
}

// The parts of the multipart/form-data body in req.body (RFC 7578) into req.files; the body is
// emptied. A 400 for a form that cannot be read, a 413 past kMaxFormParts parts.
void read_multipart_form(Request& req) {
  const std::string boundary = header_parameter(req.get_header_value("Content-Type"), "boundary");
  const auto malformed = [](const std::string& why) {
    return ApiError(400, "invalid_request", "the multipart form could not be read: " + why);
  };
  if (boundary.empty()) throw malformed("its Content-Type names no boundary");
  const std::string delimiter = "--" + boundary, separator = "\r\n" + delimiter;
  const std::string_view body = req.body;
  std::size_t at = body.substr(0, delimiter.size()) == delimiter ? 0 : body.find(separator);
  if (at == std::string_view::npos) throw malformed("it has no part");
  at = body.find(delimiter, at) + delimiter.size();
  httplib::MultipartFormDataMap parts;
  for (;;) {
    if (body.substr(at, 2) == "--") break;  // the closing delimiter
    if (body.substr(at, 2) != "\r\n") throw malformed("a boundary line has text after it");
    at += 2;
    if (parts.size() == kMaxFormParts)
      throw ApiError(
          413, "too_large",
          "a multipart form may have at most " + std::to_string(kMaxFormParts) + " parts");
    httplib::MultipartFormData part;
    // Header lines up to a blank one.
    for (;;) {
      const std::size_t line_end = body.find("\r\n", at);
      if (line_end == std::string_view::npos) throw malformed("a part's header does not end");
      const std::string_view line = body.substr(at, line_end - at);
      at = line_end + 2;
      if (line.empty()) break;
      const std::size_t colon = line.find(':');
      if (colon == std::string_view::npos) throw malformed("a part's header line has no colon");
      const std::string_view name = trim_whitespace(line.substr(0, colon));
      const std::string_view value = trim_whitespace(line.substr(colon + 1));
      if (equals_ignoring_case(name, "Content-Disposition")) {
        part.name = header_parameter(value, "name");
        part.filename = header_parameter(value, "filename");
      } else if (equals_ignoring_case(name, "Content-Type")) {
        part.content_type = std::string(value);
      }
    }
    const std::size_t content_end = body.find(separator, at);
    if (content_end == std::string_view::npos) throw malformed("a part does not end");
    part.content = std::string(body.substr(at, content_end - at));
    at = content_end + separator.size();
    std::string name = part.name;
    parts.emplace(std::move(name), std::move(part));
  }
  req.files = std::move(parts);
  std::string().swap(req.body);
}

// Reads the body into req.body, or a multipart form's fields into req.files. `max_bytes` bounds
// the body as decoded: httplib applies its own limit to Content-Length only, not to chunked or
// gzip-encoded bodies (deflate packs up to about 1,000:1, so a 1 MB body may inflate to 1 GB).
void read_body(Request& req, Response& res, const httplib::ContentReader& content_reader,
               std::size_t max_bytes) {
  // A body that may be large (announced so, chunked, or encoded) waits for a slot of its own.
  std::size_t announced = 0;
  const std::string length = req.get_header_value("Content-Length");
  const auto [end, ec] = std::from_chars(length.data(), length.data() + length.size(), announced);
  if (ec != std::errc() || end != length.data() + length.size() || announced > kSmallBodyBytes ||
      req.has_header("Transfer-Encoding") || req.has_header("Content-Encoding"))
    if (!ConnectionThreads::acquire(ConnectionThreads::Slot::large_body, kBodySlotPatience)) {
      HttpServer::close_after_answer();  // the body is not read
      throw server_busy(res, "reading a large request body");
    }
  const auto start = std::chrono::steady_clock::now();
  std::size_t received = 0;
  bool too_slow = false, too_large = false;
  const auto keeps_coming = [&](std::size_t length) {
    received += length;
    if (received > max_bytes) {
      too_large = true;
      return false;
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    too_slow = seconds > kBodyGraceSeconds && received < kMinBodyRate * seconds;
    return !too_slow;
  };
  // The whole body at once, a multipart form's boundaries and part headers included, so that
  // the limit counts every byte it decodes to (httplib's form parser counted only the parts'
  // contents: a body of empty parts escaped every limit). Grown by doubling, a large upload holds
  // its old and new buffers together (up to 3x its size) while the last megabytes come in.
  if (req.has_header("Content-Length") && !req.has_header("Content-Encoding"))
    req.body.reserve(std::min(announced, max_bytes));
  const bool complete = content_reader([&](const char* data, std::size_t length) {
    req.body.append(data, length);
    return keeps_coming(length);
  });
  ConnectionThreads::release(ConnectionThreads::Slot::large_body);
  if (complete) {
    if (req.is_multipart_form_data()) read_multipart_form(req);
    return;
  }
  HttpServer::close_after_answer();  // the rest of the body is not a request
  if (res.status == 413 || too_large)
    throw ApiError(413, "too_large", "the request body is over the limit (--max-upload-mb)");
  if (too_slow) throw ApiError(408, "request_timeout", "the request body arrived too slowly");
  throw ApiError(400, "invalid_request", "the request body could not be read");
}

// httplib's regular expression for a route as the spec writes it: each "{name}" becomes a group
// of one path segment without dots, "." is literal. Written out by hand because building it with
// std::regex instantiates libstdc++'s regex compiler here, which GCC 12 warns about
// (-Wmaybe-uninitialized) in the sanitizer build.
std::string route_pattern(const std::string& path) {
  std::string pattern;
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (path[i] == '{') {
      const std::size_t close = path.find('}', i);
      if (close == std::string::npos) throw std::logic_error("route " + path + ": no closing }");
      pattern += "([^/.]+)";
      i = close;
    } else {
      if (path[i] == '.') pattern += '\\';
      pattern += path[i];
    }
  }
  return pattern;
}

// Whether `path` matches the route as route_pattern's expression does: "{name}" is one or more
// characters other than '/' and '.', the rest literal.
bool route_matches(std::string_view route, std::string_view path) {
  std::size_t j = 0;
  for (std::size_t i = 0; i < route.size(); ++i) {
    if (route[i] == '{') {
      const std::size_t start = j;
      while (j < path.size() && path[j] != '/' && path[j] != '.') ++j;
      if (j == start) return false;
      i = route.find('}', i);
    } else if (j >= path.size() || path[j++] != route[i]) {
      return false;
    }
  }
  return j == path.size();
}

class Router {
 public:
  Router(httplib::Server& http, Metrics& metrics, std::size_t max_body)
      : http_(http), metrics_(metrics), max_body_(max_body) {}

  // "{name}" in the path matches one path segment without dots, passed in req.matches.
  // `computes`: the handler takes a work slot (http_server.h); the cheap answers (health,
  // metrics, the route list and the spec) take none, so they are answered while every slot is
  // busy.
  void add(const std::string& method, const std::string& path, Handler handler,
           bool computes = true) {
    routes_.push_back({method, path});
    const std::string pattern = route_pattern(path);
    auto timed = [this, method, path](const Request& req, Response& res, const Handler& handler) {
      const auto start = std::chrono::steady_clock::now();
      run(handler, req, res);
      if (res.status == -1) res.status = 200;
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      set_server_timing(res, seconds);
      metrics_.record(method, path, res.status, seconds);
    };
    // The handler computes with a work slot (http_server.h), taken once the body is read and
    // given back once the answer is made: sending it, at the client's pace, needs none.
    const Handler working = [handler, computes](const Request& req, Response& res) {
      if (computes && !ConnectionThreads::acquire(ConnectionThreads::Slot::work, kWorkSlotPatience))
        throw server_busy(res, "computing an answer");
      struct Release {
        ~Release() { ConnectionThreads::release(ConnectionThreads::Slot::work); }
      } release;
      handler(req, res);
    };
    if (method == "GET") {
      http_.Get(pattern,
                [timed, working](const Request& req, Response& res) { timed(req, res, working); });
    } else if (method == "DELETE") {
      http_.Delete(pattern, [timed, working](const Request& req, Response& res) {
        timed(req, res, working);
      });
    } else if (method == "POST") {
      // Bodies are read here rather than by httplib, which caps form-encoded bodies (curl's
      // default for --data-binary) at 8 KiB and parses them as a query string.
      http_.Post(pattern, [timed, working, max_body = max_body_](
                              const Request& req, Response& res,
                              const httplib::ContentReader& content_reader) {
        Request with_body = req;
        // httplib reads the body as it arrives, unparsed (read_body parses a form itself, once
        // it knows the whole body is within the limit).
        if (req.is_multipart_form_data()) const_cast<Request&>(req).headers.erase("Content-Type");
        timed(with_body, res, [&](const Request&, Response& r) {
          read_body(with_body, r, content_reader, max_body);
          working(with_body, r);
        });
      });
    } else {
      throw std::logic_error("unsupported method " + method);
    }
  }
  const std::vector<Route>& routes() const { return routes_; }
  // Whether a route reads a body for this method and path (POST routes alone do).
  bool takes_body(const std::string& method, const std::string& path) const {
    return std::any_of(routes_.begin(), routes_.end(), [&](const Route& route) {
      return route.method == method && method == "POST" && route_matches(route.path, path);
    });
  }
  // The methods of the routes whose path matches (for a 405's Allow), HEAD with GET.
  std::string allowed_methods(const std::string& path) const {
    std::string allow;
    for (const Route& route : routes_) {
      if (!route_matches(route.path, path) || allow.find(route.method) != std::string::npos)
        continue;
      allow += (allow.empty() ? "" : ", ") + route.method;
      if (route.method == "GET") allow += ", HEAD";
    }
    return allow;
  }

 private:
  static void run(const Handler& handler, const Request& req, Response& res) {
    try {
      handler(req, res);
    } catch (...) {
      send_exception(req, res, std::current_exception());
    }
  }

  httplib::Server& http_;
  Metrics& metrics_;
  std::size_t max_body_;
  std::vector<Route> routes_;
};

// A request answered without its body being read: what follows on the connection is not a
// request, so it closes (the lingering close drops the body, and the client gets this answer
// rather than a reset or a 400 for its body's bytes).
void refuse_unread(const Request& req, Response& res, Metrics& metrics, int status,
                   const std::string& code, const std::string& message, const char* label) {
  send_error(res, status, code, message);
  res.set_header("Connection", "close");
  set_server_timing(res);
  HttpServer::close_after_answer();
  metrics.record(req.method, label, status, 0.0);
}

std::string no_route(const Request& req) { return "no route for " + req.method + " " + req.path; }
std::string not_a_method(const Request& req, const std::string& allow) {
  return req.method + " is not a method of " + req.path + " (allowed: " + allow + ")";
}

bool is_allowed(const std::string& allow, const std::string& method) {
  for (std::size_t at = 0; at < allow.size();) {
    const std::size_t end = std::min(allow.find(", ", at), allow.size());
    if (allow.compare(at, end - at, method) == 0) return true;
    at = end + 2;
  }
  return false;
}

bool token_matches(const std::string& given, const std::string& token) {
  // Constant time in the token's length, so the comparison leaks nothing about it.
  unsigned char diff = given.size() != token.size();
  for (std::size_t i = 0; i < token.size(); ++i)
    diff |= static_cast<unsigned char>(token[i] ^ (i < given.size() ? given[i] : 0));
  return diff == 0;
}

// "Authorization: Bearer <token>", the scheme in any case (RFC 9110, 11.1).
bool authorized(const Request& req, const std::string& token) {
  const std::string header = req.get_header_value("Authorization");
  constexpr std::string_view scheme = "bearer ";
  if (header.size() < scheme.size()) return false;
  for (std::size_t i = 0; i < scheme.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(header[i])) != scheme[i]) return false;
  return token_matches(header.substr(scheme.size()), token);
}

}  // namespace

void install_routes(httplib::Server& http, Service& service, Metrics& metrics,
                    const HttpOptions& options) {
  auto router = std::make_shared<Router>(http, metrics, service.options().max_upload_bytes);
  Router& r = *router;

  constexpr bool kCheap = false;  // needs no work slot (Router::add)
  r.add(
      "GET", "/api",
      [router](const Request&, Response& res) {
        json routes = json::array();
        for (const Route& route : router->routes())
          routes.push_back({{"method", route.method}, {"path", route.path}});
        send_json(res, 200, {{"routes", routes}});
      },
      kCheap);

  r.add(
      "GET", "/api/health",
      [](const Request&, Response& res) {
        send_json(res, 200, {{"status", "ok"}, {"version", kVersion}});
      },
      kCheap);

  r.add(
      "GET", "/api/openapi.yaml",
      [](const Request&, Response& res) { res.set_content(openapi_yaml(), "application/yaml"); },
      kCheap);

  // ---- meshes ----
  r.add("POST", "/api/meshes", [&service](const Request& req, Response& res) {
    std::string name = req.get_param_value("name");
    std::string weld = req.has_param("weld") ? req.get_param_value("weld") : "exact";
    std::string_view bytes = req.body;
    if (req.is_multipart_form_data()) {
      if (!req.has_file("file"))
        throw ApiError(400, "invalid_request", "the multipart form has no \"file\" field");
      const auto& files = req.files;
      const auto& file = files.find("file")->second;
      bytes = file.content;
      if (name.empty()) name = file.filename;
      if (req.has_file("weld") && !req.has_param("weld")) weld = files.find("weld")->second.content;
    }
    if (bytes.empty()) throw ApiError(400, "invalid_mesh", "the upload is empty");
    if (name.size() > 200)
      throw ApiError(422, "invalid_parameter", "name is longer than 200 bytes");
    const Service::Upload upload = service.upload(bytes, name, requests::parse_weld(weld, "weld"));
    res.set_header("Location", "/api/meshes/" + upload.mesh.id);
    send_json(res, upload.created ? 201 : 200, mesh_json(upload.mesh));
  });

  r.add("GET", "/api/meshes", [&service](const Request& req, Response& res) {
    const int limit = query_int(req, "limit", kDefaultPage, 1, kMaxPage);
    // One more than the page: whether a next page exists.
    const std::vector<StoredMesh> page = service.list(
        cursor_position(req.get_param_value("cursor")), static_cast<std::size_t>(limit) + 1);
    json meshes = json::array(), next = nullptr;
    for (const StoredMesh& mesh : page) {
      if (static_cast<int>(meshes.size()) == limit) {
        next = list_cursor(page[meshes.size() - 1]);
        break;
      }
      meshes.push_back(mesh_json(mesh));
    }
    send_json(res, 200, {{"meshes", meshes}, {"next_cursor", next}});
  });

  r.add("GET", "/api/meshes/{id}", [&service](const Request& req, Response& res) {
    send_json(res, 200, mesh_json(service.info(req.matches[1])));
  });

  r.add("DELETE", "/api/meshes/{id}", [&service](const Request& req, Response& res) {
    service.remove(req.matches[1]);
    res.status = 204;
  });

  r.add("GET", "/api/meshes/{id}/mesh.glb", [&service](const Request& req, Response& res) {
    send_glb(req, res, *service.mesh(req.matches[1]));
  });

  r.add("GET", "/api/meshes/{id}/mesh.obj", [&service](const Request& req, Response& res) {
    res.set_content(write_mesh(*service.mesh(req.matches[1]), MeshFormat::obj), "model/obj");
  });

  // ---- operators ----
  auto operator_matrix = [&service](bool mass) {
    return [&service, mass](const Request& req, Response& res) {
      const std::string id = req.matches[1];
      service.info(id);
      const LaplacianKind laplacian = laplacian_kind(req.matches[2]);
      const MassKind kind =
          mass_kind(req.has_param("mass") ? req.get_param_value("mass") : "voronoi");
      auto ops = service.operators(id, laplacian, kind);
      res.set_content(write_matrix_market(mass ? diagonal_matrix(ops->mass) : ops->laplacian),
                      "text/plain");
    };
  };
  r.add("GET", "/api/meshes/{id}/operators/{laplacian}/laplacian.mtx", operator_matrix(false));
  r.add("GET", "/api/meshes/{id}/operators/{laplacian}/mass.mtx", operator_matrix(true));

  // ---- spectra and jobs ----
  r.add("POST", "/api/meshes/{id}/spectra", [&service](const Request& req, Response& res) {
    const std::string id = req.matches[1];
    const json body = body_object(req);
    requests::JsonFields fields(body);
    const requests::SpectrumSpec spec =
        requests::parse_spectrum(fields, request_limits(service, id));
    auto outcome = service.request_spectrum(id, spec.laplacian, spec.mass, spec.k);
    if (auto* cached = std::get_if<std::shared_ptr<const Spectrum>>(&outcome)) {
      send_json(res, 200, spectrum_json(**cached));
      return;
    }
    const JobSnapshot& job = std::get<JobSnapshot>(outcome);
    res.set_header("Location", "/api/jobs/" + job.id);
    send_json(res, 202, {{"job", job_json(job)}});
  });

  auto find_spectrum = [&service](const Request& req) {
    const std::string id = req.matches[1];
    service.info(id);
    const LaplacianKind laplacian = laplacian_kind(req.matches[2]);
    const MassKind mass =
        mass_kind(req.has_param("mass") ? req.get_param_value("mass") : "voronoi");
    auto spectrum = service.spectrum(id, laplacian, mass);
    if (!spectrum)
      throw ApiError(404, "not_computed",
                     "no " + operator_name(laplacian, mass) + " spectrum is computed for mesh " +
                         id + "; POST /api/meshes/" + id + "/spectra to start one");
    return spectrum;
  };
  auto eigenvector_index = [](const Request& req, const Spectrum& spectrum) {
    const std::string text = req.matches[3];
    int i = -1;
    auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), i);
    if (ec != std::errc() || end != text.data() + text.size() || i < 0)
      throw ApiError(422, "invalid_parameter", "eigenvector index must be a non-negative integer");
    if (i >= spectrum.basis.size())
      throw ApiError(404, "not_found",
                     "eigenvector " + text +
                         " is beyond the computed k = " + std::to_string(spectrum.basis.size()));
    return i;
  };

  r.add("GET", "/api/meshes/{id}/spectra/{laplacian}",
        [find_spectrum](const Request& req, Response& res) {
          send_json(res, 200, spectrum_json(*find_spectrum(req)));
        });

  r.add("GET", "/api/meshes/{id}/spectra/{laplacian}/eigenvectors/{i}",
        [find_spectrum, eigenvector_index](const Request& req, Response& res) {
          auto spectrum = find_spectrum(req);
          const Eigen::VectorXd values =
              spectrum->basis.vectors.col(eigenvector_index(req, *spectrum));
          if (accepts(req, "application/octet-stream")) {
            send_float32(res, values);
            return;
          }
          send_json(
              res, 200,
              {{"values", std::vector<double>(values.data(), values.data() + values.size())}});
        });

  r.add("GET", "/api/meshes/{id}/spectra/{laplacian}/eigenvectors/{i}.glb",
        [&service, find_spectrum, eigenvector_index](const Request& req, Response& res) {
          auto spectrum = find_spectrum(req);
          Mesh coloured = *service.mesh(req.matches[1]);
          coloured.layout = nullptr;  // the eigenvector's colours, not the input's attributes
          coloured.colors =
              eigenvector_colors(spectrum->basis, eigenvector_index(req, *spectrum)).colors;
          send_glb(req, res, std::move(coloured));
        });

  r.add("GET", "/api/jobs/{id}", [&service](const Request& req, Response& res) {
    auto job = service.jobs().find(req.matches[1]);
    if (!job) throw ApiError(404, "not_found", "no job with id '" + req.matches[1].str() + "'");
    send_json(res, 200, job_json(*job));
  });

  r.add("DELETE", "/api/jobs/{id}", [&service](const Request& req, Response& res) {
    if (!service.jobs().cancel(req.matches[1]))
      throw ApiError(404, "not_found", "no job with id '" + req.matches[1].str() + "'");
    send_json(res, 200, job_json(*service.jobs().find(req.matches[1])));
  });

  // ---- processing ----
  // Each parses its spec (requests/requests.h), applies it and encodes the answer.
  r.add("POST", "/api/meshes/{id}/filter", [&service](const Request& req, Response& res) {
    const std::string id = req.matches[1];
    const requests::Limits limits = request_limits(service, id);
    const json body = body_object(req);
    requests::JsonFields fields(body);
    const requests::FilterSpec spec = requests::parse_filter(fields, limits);
    send_positions(req, res, *service.mesh(id), filter_positions(service, id, spec));
  });

  r.add("POST", "/api/meshes/{id}/edit", [&service](const Request& req, Response& res) {
    const std::string id = req.matches[1];
    const requests::Limits limits = request_limits(service, id);
    const json body = body_object(req);
    requests::JsonFields fields(body);
    const requests::EditSpec spec = requests::parse_edit(fields, limits);
    const bool wants_rows =
        accepts(req, "application/json") || accepts(req, "application/octet-stream");
    if (spec.roi_answer && !wants_rows)
      throw ApiError(422, "invalid_parameter",
                     "\"answer\": \"roi\" gives positions only: send Accept: application/json or "
                     "application/octet-stream (a GLB holds the whole mesh)");
    const EditResult edit = edit_positions(service, id, spec);
    res.set_header("X-Factorization", edit.reused_factorization ? "reused" : "computed");
    res.set_header("X-ROI-Count", std::to_string(edit.roi.size()));
    if (!spec.roi_answer) {
      send_positions(req, res, *service.mesh(id), edit.positions);
      return;
    }
    // Only the ROI's rows, in ascending id order: what a drag needs to update its copy.
    Eigen::MatrixX3d rows(static_cast<Eigen::Index>(edit.roi.size()), 3);
    for (std::size_t i = 0; i < edit.roi.size(); ++i)
      rows.row(static_cast<Eigen::Index>(i)) = edit.positions.row(edit.roi[i]);
    check_answer_range(rows);
    if (accepts(req, "application/json")) {
      json positions = json::array();
      for (Eigen::Index i = 0; i < rows.rows(); ++i)
        positions.push_back({rows(i, 0), rows(i, 1), rows(i, 2)});
      send_json(res, 200, {{"vertices", edit.roi}, {"positions", positions}});
    } else {
      send_float32(res, rows);
    }
  });

  r.add("POST", "/api/meshes/{id}/roi", [&service](const Request& req, Response& res) {
    const std::string id = req.matches[1];
    const requests::Limits limits = request_limits(service, id);
    const json body = body_object(req);
    requests::JsonFields fields(body);
    const auto roi = roi_vertices(service, id, requests::parse_roi(fields, limits));
    res.set_header("X-ROI-Count", std::to_string(roi->size()));
    if (accepts(req, "application/octet-stream")) {
      static_assert(std::endian::native == std::endian::little);
      std::string bytes(sizeof(std::uint32_t) * roi->size(), '\0');
      for (std::size_t i = 0; i < roi->size(); ++i) {
        const auto v = static_cast<std::uint32_t>((*roi)[i]);
        std::memcpy(bytes.data() + sizeof v * i, &v, sizeof v);
      }
      res.set_content(bytes, "application/octet-stream");
      return;
    }
    send_json(res, 200, {{"vertices", *roi}, {"count", roi->size()}});
  });

  r.add(
      "GET", "/metrics",
      [&service, &metrics](const Request&, Response& res) {
        res.set_content(
            metrics.render(service.cache().stats(), service.jobs().counts(),
                           {service.job_memory_reserved(), service.options().job_memory_bytes}),
            "text/plain; version=0.0.4");
      },
      kCheap);

  // ---- around the routes ----
  http.set_pre_routing_handler([token = options.token, &metrics, router,
                                max_body = service.options().max_upload_bytes](const Request& req,
                                                                               Response& res) {
    routing_started = std::chrono::steady_clock::now();
    // Framing that a proxy could read otherwise (two Content-Lengths, one beside
    // Transfer-Encoding, ...) never gets here: the poller answers it 400 (http_server.cpp).
    // A body announced over the limit is refused before it is read: httplib would read and drop
    // all of it first, at whatever pace the client sends it, holding the connection's slot.
    if (const std::string length = req.get_header_value("Content-Length"); !length.empty()) {
      std::size_t announced = 0;
      auto [end, ec] = std::from_chars(length.data(), length.data() + length.size(), announced);
      if (ec == std::errc::result_out_of_range || (ec == std::errc() && announced > max_body)) {
        refuse_unread(req, res, metrics, 413, "too_large",
                      "the request body is over the limit (--max-upload-mb)", "(unmatched)");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    // A request with neither framing header has no body (RFC 9112, 6.3); httplib would read one
    // until the connection closes or its read times out.
    if (!req.has_header("Content-Length") && !req.has_header("Transfer-Encoding"))
      const_cast<Request&>(req).set_header("Content-Length", "0");
    // A multi-range answer holds a copy of the body per range (1,500 ranges of a 1 MB file are
    // 1.5 GB): such requests get the whole body, as HTTP allows (RFC 9110, 14.2). The request
    // is httplib's own, handed over as const.
    if (req.ranges.size() > 1) {
      auto& request = const_cast<Request&>(req);
      request.ranges.clear();
      request.headers.erase("Range");
    }
    const bool has_body =
        req.has_header("Transfer-Encoding") || req.get_header_value("Content-Length") != "0";
    // The liveness probe (load balancers, Docker's HEALTHCHECK) needs no token: it tells only
    // that the server answers and its version.
    const bool probe = req.path == "/api/health" && (req.method == "GET" || req.method == "HEAD");
    if (!token.empty() && !probe && req.path.rfind("/api", 0) == 0 && !authorized(req, token)) {
      res.set_header("WWW-Authenticate", "Bearer");
      if (has_body) {
        refuse_unread(req, res, metrics, 401, "unauthorized",
                      "this server needs \"Authorization: Bearer <token>\"", "(unauthorized)");
      } else {
        send_error(res, 401, "unauthorized", "this server needs \"Authorization: Bearer <token>\"");
        set_server_timing(res);
        metrics.record(req.method, "(unauthorized)", 401, 0.0);
      }
      return httplib::Server::HandlerResponse::Handled;
    }
    // A body sent where no route reads one is refused before it is read (after auth): a 413, or a
    // 405 for a known path. httplib would read all of it (inflating a gzip body, past every limit
    // a body route applies) only to answer 404.
    if (has_body && !router->takes_body(req.method, req.path)) {
      const std::string allow = router->allowed_methods(req.path);
      if (!allow.empty() && !is_allowed(allow, req.method)) {
        res.set_header("Allow", allow);
        refuse_unread(req, res, metrics, 405, "method_not_allowed", not_a_method(req, allow),
                      "(unmatched)");
      } else {
        refuse_unread(req, res, metrics, 413, "too_large",
                      req.method + " " + req.path + " takes no request body", "(unmatched)");
      }
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });

  // What httplib answers by itself (no route, body over the limit, unreadable request) gets
  // the same JSON error shape as everything else.
  // httplib calls it outside its own try block: it must not throw.
  http.set_error_handler(httplib::Server::HandlerWithResponse([&metrics, router](const Request& req,
                                                                                 Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    try {
      set_server_timing(res);
      // httplib knows routes per method: a known path with another method is a 405.
      if (res.status == 404)
        if (const std::string allow = router->allowed_methods(req.path); !allow.empty()) {
          res.status = 405;
          res.set_header("Allow", allow);
        }
      switch (res.status) {
        case 404:
          send_error(res, 404, "not_found", no_route(req));
          break;
        case 413:
          send_error(res, 413, "too_large", "the request body is over the limit (--max-upload-mb)");
          break;
        case 405:
          send_error(res, 405, "method_not_allowed",
                     not_a_method(req, res.get_header_value("Allow")));
          break;
        default:
          send_error(res, res.status, "invalid_request", "the request could not be read");
      }
      // A request that could not be read (or whose body was not): what follows on the
      // connection cannot be trusted to start a request.
      if (res.status != 404 && res.status != 405) {
        res.set_header("Connection", "close");
        HttpServer::close_after_answer();
      }
      metrics.record(req.method, "(unmatched)", res.status, 0.0);
    } catch (...) {
      send_exception(req, res, std::current_exception());
    }
    return httplib::Server::HandlerResponse::Handled;
  }));
  // What escapes httplib's routing (the pre-routing handler, the wrappers around handlers).
  http.set_exception_handler([](const Request& req, Response& res, std::exception_ptr error) {
    send_exception(req, res, error);
  });

  if (!options.web_dir.empty() && !http.set_mount_point("/", options.web_dir.string()))
    std::fprintf(stderr, "lapmesh serve: warning: no static files: '%s' is not a folder\n",
                 options.web_dir.c_str());
  // The page's libraries, from the installed npm packages (no CDN): only these packages, so
  // the rest of node_modules stays private. Module scripts need a JavaScript type and
  // WebAssembly.instantiateStreaming needs application/wasm. httplib gzips text/* and a bare
  // "application/javascript" on every request (no cache): for three.js that costs far more CPU
  // than it saves on loopback or a LAN (docs/web.md has the figure), so the scripts go out as
  // they are.
  http.set_file_extension_and_mimetype_mapping("js", "application/javascript; charset=utf-8");
  http.set_file_extension_and_mimetype_mapping("mjs", "application/javascript; charset=utf-8");
  http.set_file_extension_and_mimetype_mapping("wasm", "application/wasm");
  if (!options.samples_dir.empty()) http.set_mount_point("/samples/", options.samples_dir.string());
  if (!options.vendor_dir.empty())
    for (const char* package : {"three", "three-mesh-bvh"}) {
      const auto dir = options.vendor_dir / package;
      // Versioned package files: a reload need not fetch (and gzip) them again.
      if (!http.set_mount_point(std::string("/vendor/") + package + "/", dir.string(),
                                {{"Cache-Control", "max-age=3600"}}))
        std::fprintf(stderr, "lapmesh serve: warning: '%s' is not a folder (run npm ci)\n",
                     dir.c_str());
    }
}

}  // namespace lapmesh::server
