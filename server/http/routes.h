#pragma once
// The HTTP API (proto/openapi.yaml) on the transport of server/net/: the route table
// (routes.cpp), the hooks around it (hooks.h) and the static files (static_files.h).
#include <filesystem>
#include <string>

#include "server/metrics.h"
#include "server/net/http_server.h"
#include "server/service.h"

namespace lapmesh::server::http {

struct HttpOptions {
  std::string token;  // when set, every /api request needs "Authorization: Bearer <token>"
  std::filesystem::path web_dir;      // static files served at /
  std::filesystem::path samples_dir;  // the bundled sample meshes, served at /samples/
  std::filesystem::path
      vendor_dir;  // node_modules: the page's npm packages served at /vendor/<name>/
};

// Registers every route, the hooks around them and the static files. `service` and `metrics`
// must outlive the server.
void install_routes(net::HttpServer& http, Service& service, Metrics& metrics,
                    const HttpOptions& options);

// proto/openapi.yaml, compiled in so the binary always serves the spec it was built with.
const char* openapi_yaml();

}  // namespace lapmesh::server::http
