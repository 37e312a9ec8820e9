#pragma once
// How `lapmesh serve` treats connections (docs/http-api.md, "Reliability"). cpp-httplib serves each
// connection on one thread from accept to close, keep-alive included, so a client holding a
// connection without finishing a request held a thread, and enough of them (slowloris, idle
// keep-alive sockets) took every thread. Here one poller thread holds every connection that is
// not being answered: new ones, idle keep-alive ones, ones whose request header is still
// arriving, and ones being closed. A connection reaches a worker thread only once a whole
// request header has arrived, and goes back to the poller after its answer. While a request is
// worked on, the poller watches its connection for the client leaving (client_watch.h).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string_view>
#include <thread>
#include <vector>

#include "server/client_watch.h"
#include "server/http_routes.h"  // includes httplib.h after Eigen

namespace lapmesh::server {

// Whether two header names (or tokens) are equal, ignoring ASCII case.
bool equals_ignoring_case(std::string_view a, std::string_view b);
// `text` without the spaces and tabs around it (a header value's optional whitespace).
std::string_view trim_whitespace(std::string_view text);

struct ConnectionLimits {
  std::size_t max_connections =
      4096;  // open connections held (the idle one closest to its timeout yields)
  std::size_t max_threads = 256;      // requests being handled at once, waiting ones included
  std::size_t max_working = 16;       // requests computing their answer at once; more wait
  std::size_t max_large_bodies = 16;  // bodies over 64 KiB read at once (http_routes.cpp)
  int read_timeout_seconds = 3;       // longest wait for the next bytes of a request's body
  // An answer is sent as long as the client takes it at a minimum rate: at least
  // min_send_rate bytes/s over every send_window_seconds it has bytes waiting. Not a fixed time
  // per write: Linux reports a socket writable only once a third of its send buffer (MBs) has
  // drained, which a slow but steady reader takes longer than any short deadline to do.
  std::size_t min_send_rate = 16 * 1024;
  int send_window_seconds = 30;
  int idle_seconds = 5;  // a new connection that sends nothing is closed after this
  // Between requests: clients are told Keep-Alive: timeout=keep_alive_seconds, and the server
  // keeps the connection keep_alive_grace_seconds longer. Clients reuse an idle socket until
  // shortly before the timeout they were told (undici: 1 s), counted from when they read the
  // answer; a client late in reading one (a busy page, a loaded test) would otherwise send its
  // next request into a socket the server is closing. Idle connections cost no thread, and at
  // max_connections the oldest idle one is closed for a new one, so they may stay long.
  int keep_alive_seconds = 15;
  int keep_alive_grace_seconds = 15;
  int header_seconds = 10;  // a request line and headers must be complete within this
  std::size_t max_header_bytes = 64 * 1024;  // a longer request header is a 431
  int linger_seconds = 2;  // after a closing answer, what the client still sends is drained
  int backlog = 1024;      // connections the kernel queues before accept()
};

class ConnectionPoller;

// httplib's server with these limits and the listen queue settable (its own is fixed at 5).
// It serves each request with httplib's process_request on a stream of its own that keeps the
// bytes read past one request (pipelining), where httplib's loop lost them.
class HttpServer : public httplib::Server {
 public:
  explicit HttpServer(const ConnectionLimits& limits = {});
  ~HttpServer() override;
  // Call after bind_to_port / bind_to_any_port. Linux applies a second listen() to the bound
  // socket as a new queue length.
  bool set_backlog(int backlog);

  // The connection closes after this answer (a request whose body cannot be framed safely).
  static void close_after_answer();
  // When this thread's current request began to arrive (now outside a connection).
  static std::chrono::steady_clock::time_point request_started();

 private:
  bool process_and_close_socket(socket_t sock) override;
  // Answers the requests of a connection whose header is complete; the poller's dispatch.
  void serve(Connection& connection);

  ConnectionLimits limits_;
  std::unique_ptr<ConnectionPoller> poller_;
};

// A thread per request being handled, started when a request finds no idle thread, up to a
// maximum; threads stay for the next requests. Beyond the maximum, requests wait in the queue.
// Two kinds of slot bound what the threads do at once, so that neither waits for the other:
// `work`, taken once a request's body is read, for computing its answer (CPU, memory), and
// `large_body`, for reading a body over 64 KiB (memory; a body
// trickling in holds one until it is cut off). Small requests, the page's, never wait behind
// uploads. A request waits for a slot a bounded time (http_routes.cpp: then a 503 with
// Retry-After), so that requests piling up behind busy slots give back their threads. A thread
// gives back what it holds after each request.
class ConnectionThreads : public httplib::TaskQueue {
 public:
  enum class Slot { large_body, work };

  ConnectionThreads(std::size_t max_threads, std::size_t max_working, std::size_t max_large_bodies,
                    std::function<void()> before_shutdown)
      : max_threads_(max_threads),
        max_{max_large_bodies, max_working},
        before_shutdown_(std::move(before_shutdown)) {}
  void enqueue(std::function<void()> task) override;
  void shutdown() override;

  // Takes a slot of this kind for this thread's request, waiting for one up to `patience`;
  // false if none came free by then (true at once if held or outside a pool).
  static bool acquire(Slot slot, std::chrono::steady_clock::duration patience =
                                     std::chrono::steady_clock::duration::max());
  // Gives it back (no-op if not held).
  static void release(Slot slot);
  static void release_all();
  // Whether this thread's request holds a slot of this kind.
  static bool holds(Slot slot);

 private:
  void work();

  const std::size_t max_threads_;
  const std::size_t max_[2];
  const std::function<void()> before_shutdown_;
  std::mutex mutex_;
  std::condition_variable ready_, slot_free_;
  std::deque<std::function<void()>> tasks_;
  std::vector<std::thread> threads_;
  std::size_t idle_ = 0;            // threads waiting for a task, counted from their start
  std::size_t active_[2] = {0, 0};  // slots held, per kind
  bool stopping_ = false;
};

}  // namespace lapmesh::server
