#include "server/http/router.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <string_view>

#include "server/http/errors.h"
#include "server/http/framing.h"

namespace lapmesh::server::http {
namespace {

// How long a request waits for a work slot before it is a 503 (with Retry-After): waiting, it
// holds a thread. A work slot is held at most --max-request-seconds (30 s by default) per
// request.
constexpr auto kWorkSlotPatience = std::chrono::seconds(30);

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

void run(const Handler& handler, const Request& req, Response& res) {
  try {
    handler(req, res);
  } catch (...) {
    send_exception(req, res, std::current_exception());
  }
}

}  // namespace

net::RequestContext& this_request() {
  net::RequestContext* context = net::RequestContext::current();
  if (!context) throw std::logic_error("a request answered outside net::HttpServer");
  return *context;
}

void set_server_timing(Response& res, double seconds) {
  char timing[64];
  std::snprintf(timing, sizeof timing, "handler;dur=%.3f", 1000.0 * seconds);
  res.set_header("Server-Timing", timing);
}

void Router::get(const std::string& path, Handler handler, Cost cost) {
  add("GET", path, std::move(handler), cost);
}
void Router::post(const std::string& path, Handler handler) {
  add("POST", path, std::move(handler), Cost::computes);
}
void Router::del(const std::string& path, Handler handler) {
  add("DELETE", path, std::move(handler), Cost::computes);
}

void Router::add(const std::string& method, const std::string& path, Handler handler, Cost cost) {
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
  const Handler working = [handler, cost](const Request& req, Response& res) {
    net::RequestContext& context = this_request();
    if (cost == Cost::computes && !context.acquire(net::Slot::work, kWorkSlotPatience))
      throw server_busy(res, "computing an answer");
    struct Release {
      net::RequestContext& context;
      ~Release() { context.release(net::Slot::work); }
    } release{context};
    handler(req, res);
  };
  if (method == "GET") {
    http_.Get(pattern,
              [timed, working](const Request& req, Response& res) { timed(req, res, working); });
  } else if (method == "DELETE") {
    http_.Delete(pattern,
                 [timed, working](const Request& req, Response& res) { timed(req, res, working); });
  } else if (method == "POST") {
    // Bodies are read here rather than by httplib, which caps form-encoded bodies (curl's
    // default for --data-binary) at 8 KiB and parses them as a query string.
    http_.Post(pattern, [timed, working, max_body = max_body_, &bodies = bodies_](
                            const Request& req, Response& res,
                            const httplib::ContentReader& content_reader) {
      Request with_body = req;
      // httplib reads the body as it arrives, unparsed (read_body parses a form itself, once
      // it knows the whole body is within the limit).
      if (req.is_multipart_form_data()) const_cast<Request&>(req).headers.erase("Content-Type");
      timed(with_body, res, [&](const Request&, Response& r) {
        // Held until the answer is made: the body lives as long.
        const auto charged =
            read_body(with_body, r, content_reader, max_body, bodies, this_request());
        working(with_body, r);
      });
    });
  } else {
    throw std::logic_error("unsupported method " + method);
  }
}

bool Router::takes_body(const std::string& method, const std::string& path) const {
  return std::any_of(routes_.begin(), routes_.end(), [&](const Route& route) {
    return route.method == method && method == "POST" && route_matches(route.path, path);
  });
}

std::string Router::allowed_methods(const std::string& path) const {
  std::string allow;
  for (const Route& route : routes_) {
    if (!route_matches(route.path, path) || allow.find(route.method) != std::string::npos) continue;
    allow += (allow.empty() ? "" : ", ") + route.method;
    if (route.method == "GET") allow += ", HEAD";
  }
  return allow;
}

}  // namespace lapmesh::server::http
