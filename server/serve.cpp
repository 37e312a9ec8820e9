// lapmesh serve: the HTTP service.
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <thread>

#include "core/error.h"
#include "core/io/read_mesh.h"
#include "server/commands.h"
#include "server/http_routes.h"  // includes httplib.h after Eigen
#include "server/http_server.h"

namespace lapmesh::commands {
namespace {

std::size_t megabytes(cli::Args& args, const char* name, std::size_t fallback) {
  const auto value = args.int_option(name);
  if (!value) return fallback;
  if (*value < 1) throw ParameterError(std::string(name) + " must be at least 1");
  return static_cast<std::size_t>(*value) << 20;
}

int positive(cli::Args& args, const char* name, int fallback) {
  const int value = args.int_option(name).value_or(fallback);
  if (value < 1) throw ParameterError(std::string(name) + " must be at least 1");
  return value;
}

int stop_pipe[2] = {-1, -1};

}  // namespace

int serve(cli::Args& args) {
  server::ServiceOptions options;
  const std::string host = args.option("--host").value_or("127.0.0.1");
  const int port = args.int_option("--port").value_or(8080);
  if (port < 0 || port > 65535) throw ParameterError("--port must be in [0, 65535]");
  options.data_dir = args.option("--data-dir").value_or("var");
  options.cache_bytes = megabytes(args, "--cache-mb", options.cache_bytes);
  options.workers = positive(args, "--workers", options.workers);
  options.max_upload_bytes = megabytes(args, "--max-upload-mb", options.max_upload_bytes);
  options.max_vertices = positive(args, "--max-vertices", options.max_vertices);
  options.max_k = positive(args, "--max-k", options.max_k);
  options.max_queued_jobs = positive(args, "--max-queued-jobs", static_cast<int>(options.max_queued_jobs));
  server::HttpOptions http_options;
  http_options.token = args.option("--token").value_or("");
  http_options.web_dir = args.option("--web-dir").value_or(LAPMESH_SOURCE_ROOT "/web");
  http_options.samples_dir = args.option("--samples-dir").value_or(LAPMESH_SOURCE_ROOT "/data");
  http_options.vendor_dir = args.option("--vendor-dir").value_or(LAPMESH_SOURCE_ROOT "/node_modules");
  const auto preload = args.option("--preload");
  args.positionals({});

  // SIGINT/SIGTERM stop the server cleanly. The handler only writes to a pipe (libraries such as
  // OpenBLAS start threads of their own, so any thread may take the signal); a thread of ours
  // reads it and stops the server.
  if (::pipe(stop_pipe) != 0) throw std::runtime_error("cannot create a pipe");
  struct sigaction action {};
  action.sa_handler = [](int) { [[maybe_unused]] auto ignored = ::write(stop_pipe[1], "x", 1); };
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  signal(SIGPIPE, SIG_IGN);

  server::Service service(options);
  if (preload) {
    const auto upload = service.upload(read_file_bytes(*preload), *preload);
    std::printf("preloaded %s as /api/meshes/%s\n", preload->c_str(), upload.mesh.id.c_str());
  }
  server::Metrics metrics;
  const server::ConnectionLimits limits;
  server::HttpServer http(limits);
  http.set_payload_max_length(options.max_upload_bytes);
  server::install_routes(http, service, metrics, http_options);

  const int bound = port == 0 ? http.bind_to_any_port(host) : (http.bind_to_port(host, port) ? port : -1);
  if (bound < 0) {
    std::fprintf(stderr, "lapmesh serve: error: cannot listen on %s:%d\n", host.c_str(), port);
    return 2;
  }
  if (!http.set_backlog(limits.backlog))
    std::fprintf(stderr, "lapmesh serve: warning: the listen queue stays at httplib's 5\n");
  std::printf("lapmesh serve: listening on http://%s:%d/\n", host.c_str(), bound);
  std::fflush(stdout);

  std::thread stopper([&] {
    char byte;
    [[maybe_unused]] auto ignored = ::read(stop_pipe[0], &byte, 1);
    http.stop();
  });
  const bool ok = http.listen_after_bind();
  // Wakes the stopper if the server stopped by itself.
  [[maybe_unused]] auto ignored = ::write(stop_pipe[1], "x", 1);
  stopper.join();
  std::fprintf(stderr, "lapmesh serve: stopped\n");
  return ok ? 0 : 1;
}

}  // namespace lapmesh::commands
