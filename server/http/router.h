#pragma once
// The route table over httplib: routes as proto/openapi.yaml writes them ("{name}" one path
// segment), each wrapped in what every route needs (the body read, a work slot, the error
// boundary, Server-Timing and the metrics), and what the hooks ask of the table (which paths
// take a body, which methods a path has).
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "server/memory_budget.h"
#include "server/metrics.h"
#include "server/net/httplib.h"
#include "server/net/request_context.h"

namespace lapmesh::server::http {

using Request = httplib::Request;
using Response = httplib::Response;

struct Route {
  std::string method, path;  // path as written in proto/openapi.yaml
};

using Handler = std::function<void(const Request&, Response&)>;

// Server-Timing: handler;dur=<ms>.
void set_server_timing(Response& res, double seconds);

class Router {
 public:
  // `max_body`: the largest body a POST route reads (--max-upload-mb); `bodies`: what the bodies
  // being received reserve (read_body).
  Router(httplib::Server& http, Metrics& metrics, std::size_t max_body, MemoryBudget& bodies)
      : http_(http), metrics_(metrics), max_body_(max_body), bodies_(bodies) {}

  // Whether a route computes with a work slot (net/connection_threads.h), taken once its body
  // is read and given back once its answer is made (sending it, at the client's pace, needs
  // none). The cheap answers (health, metrics, the route list, the spec) take none, so they are
  // answered while every slot is busy.
  enum class Cost { computes, cheap };

  // "{name}" in the path matches one path segment without dots, passed in req.matches.
  void get(const std::string& path, Handler handler, Cost cost = Cost::computes);
  void post(const std::string& path, Handler handler);
  void del(const std::string& path, Handler handler);

  const std::vector<Route>& routes() const { return routes_; }
  // Whether a route reads a body for this method and path (POST routes alone do).
  bool takes_body(const std::string& method, const std::string& path) const;
  // The methods of the routes whose path matches (for a 405's Allow), HEAD with GET.
  std::string allowed_methods(const std::string& path) const;

 private:
  // `handler` as httplib calls it: timed, recorded, errors answered, a work slot held if it
  // computes.
  void add(const std::string& method, const std::string& path, Handler handler, Cost cost);

  httplib::Server& http_;
  Metrics& metrics_;
  std::size_t max_body_;
  MemoryBudget& bodies_;
  std::vector<Route> routes_;
};

// The context of the request an httplib callback is answering (net/request_context.h); routes
// are installed on a net::HttpServer, which makes one for every request.
net::RequestContext& this_request();

}  // namespace lapmesh::server::http
