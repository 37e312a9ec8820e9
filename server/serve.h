#pragma once
// The HTTP service as a whole: the service, the routes and the listening server, with the
// graceful shutdown. `lapmesh serve` (cli/cmd_serve.cpp) reads these options from its command
// line and environment and calls run().
#include <filesystem>
#include <optional>
#include <string>

#include "server/service.h"

namespace lapmesh::server {

struct ServeOptions {
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: any free port (printed)
  ServiceOptions service;
  std::string token;  // when set, every /api request needs "Authorization: Bearer <token>"
  std::filesystem::path web_dir, samples_dir, vendor_dir;  // see HttpOptions
  std::optional<std::string> preload;                      // a mesh file uploaded at start
  int shutdown_seconds = 8;  // the graceful shutdown's deadline
};

// SIGTERM and SIGINT start the graceful shutdown, a second one exits at once (128 + signal).
// Called first thing by `lapmesh serve`, so a signal at any moment of startup is obeyed; run()
// calls it too.
void install_stop_signals();

// Serves until a signal stops it. Returns the exit status: 0 after a graceful shutdown, 1 when
// listening failed after start, 2 when the address cannot be bound (a message on stderr).
int run(const ServeOptions& options);

}  // namespace lapmesh::server
