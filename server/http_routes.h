#pragma once
// The HTTP API (proto/openapi.yaml) on a cpp-httplib server.
#include <filesystem>
#include <string>

#include "server/metrics.h"
#include "server/service.h"

// After Eigen: httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include <httplib.h>

namespace lapmesh::server {

struct HttpOptions {
  std::string token;  // when set, every /api request needs "Authorization: Bearer <token>"
  std::filesystem::path web_dir;      // static files served at /
  std::filesystem::path samples_dir;  // the bundled sample meshes, served at /samples/
  std::filesystem::path
      vendor_dir;  // node_modules: the page's npm packages served at /vendor/<name>/
};

// Registers every route, the auth check, JSON errors for everything httplib rejects itself, and
// the static files. `service` and `metrics` must outlive the server.
void install_routes(httplib::Server& http, Service& service, Metrics& metrics,
                    const HttpOptions& options);

// proto/openapi.yaml, compiled in so the binary always serves the spec it was built with.
const char* openapi_yaml();

}  // namespace lapmesh::server
