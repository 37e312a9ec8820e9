// lapmesh serve: the HTTP service.
//
// Configuration: every option can also come from the environment, --cache-mb from
// LAPMESH_CACHE_MB and so on (LAPMESH_ + the option's name in capitals, '-' as '_'), which is how
// a container is configured; an option on the command line wins over its variable. Read every
// option through setting() so that stays true.
//
// Shutdown: the first SIGTERM or SIGINT stops accepting connections, cancels the jobs (a
// cancelled eigensolve writes nothing) and lets the requests in flight finish; then the process
// exits 0, or 1 when that takes longer than --shutdown-seconds. A second signal exits at once
// with 128 + its number. Files are written atomically (store.h), so neither exit tears one.
#include <fcntl.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>
#include <thread>

#include "lapmesh/error.h"
#include "lapmesh/io/read_mesh.h"
#include "server/commands.h"
#include "server/http_routes.h"  // includes httplib.h after Eigen
#include "server/http_server.h"

namespace lapmesh::commands {
namespace {

// The environment variable that mirrors an option: --max-upload-mb -> LAPMESH_MAX_UPLOAD_MB.
std::string environment_name(std::string_view option) {
  std::string name = "LAPMESH_";
  for (char c : option.substr(2))
    name += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return name;
}

struct Setting {
  std::string value;
  std::string source;  // "--port" or "LAPMESH_PORT", for messages
};

// The option's value from the command line, else from its environment variable.
std::optional<Setting> setting(cli::Args& args, std::string_view option) {
  if (auto value = args.option(option)) return Setting{*value, std::string(option)};
  const std::string variable = environment_name(option);
  if (const char* value = std::getenv(variable.c_str())) return Setting{value, variable};
  return std::nullopt;
}

std::string string_setting(cli::Args& args, std::string_view option, std::string fallback) {
  auto value = setting(args, option);
  return value ? value->value : fallback;
}

int int_setting(cli::Args& args, std::string_view option, int fallback, int low) {
  const auto value = setting(args, option);
  if (!value) return fallback;
  const int parsed = cli::parse_int(value->value, value->source);
  if (parsed < low)
    throw ParameterError(value->source + " must be at least " + std::to_string(low));
  return parsed;
}

std::size_t megabytes(cli::Args& args, std::string_view option, std::size_t fallback) {
  const auto value = setting(args, option);
  if (!value) return fallback;
  const int parsed = cli::parse_int(value->value, value->source);
  if (parsed < 1) throw ParameterError(value->source + " must be at least 1");
  return static_cast<std::size_t>(parsed) << 20;
}

// --token or --token-file (a mounted secret: the token then appears neither in /proc/PID/cmdline
// nor in the environment), either from the command line or else from the environment. An empty
// token is refused rather than taken as "no auth": that is what an unset variable in a compose
// file or an empty secret would otherwise silently do.
std::string token_setting(cli::Args& args) {
  auto token = args.option("--token");
  auto file = args.option("--token-file");
  std::string source = token ? "--token" : "--token-file";
  if (!token && !file) {
    const char* from_env = std::getenv("LAPMESH_TOKEN");
    const char* file_from_env = std::getenv("LAPMESH_TOKEN_FILE");
    if (from_env && file_from_env)
      throw ParameterError("set LAPMESH_TOKEN or LAPMESH_TOKEN_FILE, not both");
    if (from_env) token = from_env, source = "LAPMESH_TOKEN";
    if (file_from_env) file = file_from_env, source = "LAPMESH_TOKEN_FILE";
  }
  if (token && file) throw ParameterError("give --token or --token-file, not both");
  if (!token && !file) return "";
  if (file) {
    try {
      token = read_file_bytes(*file);
    } catch (const InputError& e) {
      throw ParameterError(source + ": " + e.what());
    }
    // `echo T > file` ends the token with a newline that is not part of it.
    while (!token->empty() && std::isspace(static_cast<unsigned char>(token->back()))) token->pop_back();
  }
  if (token->empty())
    throw ParameterError(source + " is empty (without a token the server serves without auth)");
  // A header value loses surrounding blanks and cannot hold control bytes: such a token could
  // never be sent back.
  for (char c : *token)
    if (c <= ' ' || c == 0x7f)
      throw ParameterError(source + ": the token must be printable ASCII without blanks");
  return *token;
}

// The signal handler touches only these (both async-signal-safe); a thread of ours reads the pipe
// and stops the server, since any thread (OpenBLAS's, httplib's) may take the signal.
std::atomic<int> stop_signals{0};
int stop_pipe[2] = {-1, -1};

void on_stop_signal(int signal_number) {
  if (stop_signals.fetch_add(1) > 0) ::_exit(128 + signal_number);
  [[maybe_unused]] auto ignored = ::write(stop_pipe[1], "x", 1);
}

// First thing in serve: from then on a signal is never lost, however far startup has got.
void install_stop_signals() {
  if (stop_pipe[0] < 0 && ::pipe2(stop_pipe, O_CLOEXEC | O_NONBLOCK) != 0)
    throw std::runtime_error("cannot create a pipe");
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  // A SIGINT that whoever started us ignores stays ignored: a script running the server in the
  // background (scripts/run.sh) gets the terminal's Ctrl-C itself and sends SIGTERM, which must
  // not count as a second signal.
  struct sigaction inherited {};
  sigaction(SIGINT, nullptr, &inherited);
  if (inherited.sa_handler != SIG_IGN) sigaction(SIGINT, &action, nullptr);
  signal(SIGPIPE, SIG_IGN);
}

void wait_for_stop_pipe() {
  for (;;) {
    char byte;
    if (::read(stop_pipe[0], &byte, 1) == 1) return;
    fd_set readable;
    FD_ZERO(&readable);
    FD_SET(stop_pipe[0], &readable);
    ::select(stop_pipe[0] + 1, &readable, nullptr, nullptr, nullptr);
  }
}

}  // namespace

int serve(cli::Args& args) {
  install_stop_signals();
  server::ServiceOptions options;
  const std::string host = string_setting(args, "--host", "127.0.0.1");
  const int port = int_setting(args, "--port", 8080, 0);
  if (port > 65535) throw ParameterError("the port must be in [0, 65535]");
  options.data_dir = string_setting(args, "--data-dir", "var");
  options.cache_bytes = megabytes(args, "--cache-mb", options.cache_bytes);
  options.workers = int_setting(args, "--workers", options.workers, 1);
  options.max_upload_bytes = megabytes(args, "--max-upload-mb", options.max_upload_bytes);
  options.max_vertices = int_setting(args, "--max-vertices", options.max_vertices, 1);
  options.max_k = int_setting(args, "--max-k", options.max_k, 1);
  options.max_queued_jobs =
      int_setting(args, "--max-queued-jobs", static_cast<int>(options.max_queued_jobs), 1);
  options.max_request_seconds = int_setting(args, "--max-request-seconds", 30, 1);
  const int shutdown_seconds = int_setting(args, "--shutdown-seconds", 8, 1);
  server::HttpOptions http_options;
  http_options.token = token_setting(args);
  http_options.web_dir = string_setting(args, "--web-dir", LAPMESH_SOURCE_ROOT "/web");
  http_options.samples_dir = string_setting(args, "--samples-dir", LAPMESH_SOURCE_ROOT "/data");
  http_options.vendor_dir = string_setting(args, "--vendor-dir", LAPMESH_SOURCE_ROOT "/node_modules");
  const auto preload = setting(args, "--preload");
  args.positionals({});

  // Indexing the store and the preload can take a while; a signal meanwhile ends startup there.
  auto service = std::make_unique<server::Service>(options);
  if (preload && stop_signals == 0) {
    const auto upload = service->upload(read_file_bytes(preload->value), preload->value);
    std::printf("preloaded %s as /api/meshes/%s\n", preload->value.c_str(), upload.mesh.id.c_str());
  }
  server::Metrics metrics;
  const server::ConnectionLimits limits;
  server::HttpServer http(limits);
  http.set_payload_max_length(options.max_upload_bytes);
  // SO_REUSEADDR only: httplib's default also sets SO_REUSEPORT, with which a second server on a
  // taken port starts silently and the kernel splits the clients between the two.
  http.set_socket_options([](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  server::install_routes(http, *service, metrics, http_options);

  errno = 0;
  const int bound = port == 0 ? http.bind_to_any_port(host) : (http.bind_to_port(host, port) ? port : -1);
  if (bound < 0) {
    const int error = errno;
    std::fprintf(stderr, "lapmesh serve: error: cannot listen on %s:%d: %s\n", host.c_str(), port,
                 error == EADDRINUSE ? "the address is in use (another server on this port?)"
                 : error != 0        ? std::strerror(error)
                                     : "cannot resolve or bind the address");
    return 2;
  }
  if (!http.set_backlog(limits.backlog))
    std::fprintf(stderr, "lapmesh serve: warning: the listen queue stays at httplib's 5\n");
  if (stop_signals != 0) {
    std::fprintf(stderr, "lapmesh serve: stopped before listening\n");
    return 0;
  }
  std::printf("lapmesh serve: listening on http://%s:%d/\n", host.c_str(), bound);
  std::fflush(stdout);

  std::mutex mutex;
  std::condition_variable finished_changed;
  bool finished = false;
  std::atomic<bool> listen_returned{false};
  std::thread stopper([&] {
    wait_for_stop_pipe();
    if (stop_signals == 0) return;  // the server stopped by itself
    std::fprintf(stderr,
                 "lapmesh serve: stopping: no new connections, jobs cancelled, waiting up to %d s "
                 "for the requests in flight\n", shutdown_seconds);
    {
      std::lock_guard lock(mutex);
      if (service) {
        service->jobs().cancel_prefix("");
        service->work_limit().stop_all();  // requests computing now stop at their next iteration
      }
    }
    // stop() does nothing before listen_after_bind has begun: wait for that (or for its failure).
    while (!http.is_running() && !listen_returned) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    http.stop();
    std::unique_lock lock(mutex);
    if (!finished_changed.wait_for(lock, std::chrono::seconds(shutdown_seconds), [&] { return finished; })) {
      std::fprintf(stderr, "lapmesh serve: still busy after %d s (--shutdown-seconds): exiting\n",
                   shutdown_seconds);
      ::_exit(1);
    }
  });
  const bool ok = http.listen_after_bind();
  listen_returned = true;
  if (stop_signals == 0) {
    [[maybe_unused]] auto ignored = ::write(stop_pipe[1], "x", 1);  // wakes the stopper
  }
  std::unique_ptr<server::Service> finishing;
  {
    std::lock_guard lock(mutex);  // not while the stopper cancels its jobs
    finishing = std::move(service);
  }
  finishing.reset();  // joins the job workers
  {
    std::lock_guard lock(mutex);
    finished = true;
  }
  finished_changed.notify_all();
  stopper.join();
  std::fprintf(stderr, "lapmesh serve: stopped\n");
  return ok ? 0 : 1;
}

}  // namespace lapmesh::commands
