#pragma once
// What runs around every route, not in any: the guards before routing (a body announced over
// the limit, a body sent where no route reads one, the token), JSON errors for everything
// httplib answers itself (no route, a method the path lacks, an unreadable request), and the
// last net for exceptions. Each records its answer in the metrics.
#include <cstddef>
#include <memory>
#include <string>

#include "server/http/router.h"
#include "server/metrics.h"
#include "server/net/httplib.h"

namespace lapmesh::server::http {

struct HookOptions {
  std::string token;         // when set, every /api request but the health probe needs it
  std::size_t max_body = 0;  // --max-upload-mb
};

// `router` and `metrics` must outlive the server.
void install_hooks(httplib::Server& http, std::shared_ptr<const Router> router, Metrics& metrics,
                   const HookOptions& options);

}  // namespace lapmesh::server::http
