// lapmesh serve: the HTTP service (server::run; the options are read by cli/cmd_serve.cpp).
//
// Shutdown: the first SIGTERM or SIGINT stops accepting connections, cancels the jobs (a
// cancelled eigensolve writes nothing) and lets the requests in flight finish; then the process
// exits 0, or 1 when that takes longer than --shutdown-seconds. A second signal exits at once
// with 128 + its number. Files are written atomically (store.h), so neither exit tears one.
#include "server/serve.h"

#include <fcntl.h>
#include <malloc.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "lapmesh/io/read_mesh.h"
#include "server/http/routes.h"
#include "server/net/http_server.h"

namespace lapmesh::server {
namespace {

// The signal handler touches only these (both async-signal-safe); a thread of ours reads the pipe
// and stops the server, since any thread (OpenBLAS's, httplib's) may take the signal.
std::atomic<int> stop_signals{0};
int stop_pipe[2] = {-1, -1};

void on_stop_signal(int signal_number) {
  if (stop_signals.fetch_add(1) > 0) ::_exit(128 + signal_number);
  [[maybe_unused]] auto ignored = ::write(stop_pipe[1], "x", 1);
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

namespace {

// glibc gives a thread that finds the heap locked an arena of its own (up to 8 per core), and
// what one arena frees only that arena reuses: with a thread per connection the heap grew far
// past --cache-mb as different threads built and freed the same kinds of factorisations
// (docs/deploy.md has the figures). Two arenas keep most of the parallelism. MALLOC_ARENA_MAX or
// GLIBC_TUNABLES set by the operator win. Called before the service starts its threads.
void limit_malloc_arenas() {
  if (!std::getenv("MALLOC_ARENA_MAX") && !std::getenv("GLIBC_TUNABLES")) ::mallopt(M_ARENA_MAX, 2);
}

// Each connection is a descriptor: the soft limit (often 1,024) is raised to the hard one, and
// the connections held stay under it with room for the store's files and the pipes.
std::size_t open_connection_limit(std::size_t wanted) {
  constexpr rlim_t kOtherDescriptors = 128;
  rlimit limit{};
  if (::getrlimit(RLIMIT_NOFILE, &limit) != 0) return wanted;
  if (limit.rlim_cur < limit.rlim_max) {
    rlimit raised = limit;
    raised.rlim_cur = limit.rlim_max;
    if (::setrlimit(RLIMIT_NOFILE, &raised) == 0) limit = raised;
  }
  if (limit.rlim_cur == RLIM_INFINITY) return wanted;
  const rlim_t usable = limit.rlim_cur > 2 * kOtherDescriptors ? limit.rlim_cur - kOtherDescriptors
                                                               : limit.rlim_cur / 2;
  return std::min<std::size_t>(wanted, usable);
}

// Gives freed memory back to the system at most once a second, after the cache was used (it may
// have evicted) or a job ended: glibc returns only the top of a heap by itself, so the pages of
// an evicted factorisation in the middle of one stayed resident.
class MemoryTrimmer {
 public:
  explicit MemoryTrimmer(Service& service) : thread_([this, &service] { run(service); }) {}
  ~MemoryTrimmer() {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }

 private:
  void run(Service& service) {
    std::uint64_t seen = 0;
    int trims = 0;
    std::unique_lock lock(mutex_);
    while (!wake_.wait_for(lock, std::chrono::seconds(1), [this] { return stopping_; })) {
      const CacheStats cache = service.cache().stats();
      std::uint64_t activity =
          cache.hits + cache.misses + cache.evictions + service.large_uploads();
      for (const auto& [state, count] : service.jobs().counts())
        if (state != JobState::queued && state != JobState::running)
          activity += static_cast<std::uint64_t>(count);
      // Also the second after: what a request held (an upload's body) is freed once it ends.
      if (activity != seen) trims = 2;
      seen = activity;
      if (trims == 0) continue;
      --trims;
      ::malloc_trim(0);
    }
  }

  std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::thread thread_;  // last: it uses the members above
};

}  // namespace

int run(const ServeOptions& options) {
  install_stop_signals();
  limit_malloc_arenas();
  // Indexing the store and the preload can take a while; a signal meanwhile ends startup there.
  auto service = std::make_unique<Service>(options.service);
  auto trimmer = std::make_unique<MemoryTrimmer>(*service);
  if (options.preload && stop_signals == 0) {
    const auto upload = service->upload(read_file_bytes(*options.preload), *options.preload);
    std::printf("preloaded %s as /api/meshes/%s\n", options.preload->c_str(),
                upload.mesh.id.c_str());
  }
  Metrics metrics;
  net::ConnectionLimits limits;
  limits.max_connections = open_connection_limit(limits.max_connections);
  net::HttpServer http(limits);
  http.set_payload_max_length(options.service.max_upload_bytes);
  // SO_REUSEADDR only: httplib's default also sets SO_REUSEPORT, with which a second server on a
  // taken port starts silently and the kernel splits the clients between the two.
  http.set_socket_options([](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  http::HttpOptions http_options;
  http_options.token = options.token;
  http_options.web_dir = options.web_dir;
  http_options.samples_dir = options.samples_dir;
  http_options.vendor_dir = options.vendor_dir;
  http::install_routes(http, *service, metrics, http_options);

  errno = 0;
  const int bound = options.port == 0
                        ? http.bind_to_any_port(options.host)
                        : (http.bind_to_port(options.host, options.port) ? options.port : -1);
  if (bound < 0) {
    const int error = errno;
    std::fprintf(stderr, "lapmesh serve: error: cannot listen on %s:%d: %s\n", options.host.c_str(),
                 options.port,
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
  std::printf("lapmesh serve: listening on http://%s:%d/\n", options.host.c_str(), bound);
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
                 "for the requests in flight\n",
                 options.shutdown_seconds);
    {
      std::lock_guard lock(mutex);
      if (service) {
        service->jobs().cancel_prefix("");
        service->work_limit().stop_all();  // requests computing now stop at their next iteration
      }
    }
    // stop() does nothing before listen_after_bind has begun: wait for that (or for its failure).
    while (!http.is_running() && !listen_returned)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    http.stop();
    std::unique_lock lock(mutex);
    if (!finished_changed.wait_for(lock, std::chrono::seconds(options.shutdown_seconds),
                                   [&] { return finished; })) {
      std::fprintf(stderr, "lapmesh serve: still busy after %d s (--shutdown-seconds): exiting\n",
                   options.shutdown_seconds);
      ::_exit(1);
    }
  });
  const bool ok = http.listen_after_bind();
  listen_returned = true;
  if (stop_signals == 0) {
    [[maybe_unused]] auto ignored = ::write(stop_pipe[1], "x", 1);  // wakes the stopper
  }
  trimmer.reset();
  std::unique_ptr<Service> finishing;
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

}  // namespace lapmesh::server
