#pragma once
// How `lapmesh serve` treats connections (README "Reliability"). cpp-httplib serves each
// connection on one thread from accept to close, keep-alive included, so the number of threads
// bounds the clients served at once, and a client that holds a connection without finishing a
// request holds a thread. The settings here keep that cheap: TCP_NODELAY, short read and idle
// deadlines, threads started as connections arrive, a deep listen queue.
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "server/http_routes.h"  // includes httplib.h after Eigen

namespace lapmesh::server {

struct ConnectionLimits {
  std::size_t max_threads = 256;            // connections served at once; more wait for a thread
  std::size_t max_active_connections = 16;  // connections past their first request; more wait
  int read_timeout_seconds = 3;             // longest wait for the next bytes of a request
  int write_timeout_seconds = 5;            // longest wait for the client to take more of an answer
  int idle_seconds = 5;     // an idle connection (new or between requests) is closed
  int header_seconds = 10;  // a request line and headers must be complete within this
  int backlog = 1024;       // connections the kernel queues before accept()
};

// httplib's server with these limits and the listen queue settable (its own is fixed at 5).
// It serves each connection with a loop of its own around httplib's process_request: httplib's
// loop makes a new stream, with an empty read buffer, for every request, so the bytes of
// pipelined requests read along with the first were lost (no answer), and it bounds each read
// but not a whole header (a header line every 2 s held a thread for ever).
class HttpServer : public httplib::Server {
 public:
  explicit HttpServer(const ConnectionLimits& limits = {});
  // Call after bind_to_port / bind_to_any_port. Linux applies a second listen() to the bound
  // socket as a new queue length.
  bool set_backlog(int backlog);

  // From a handler (or the pre-routing handler) of this thread's connection: the request's
  // header is complete, the header deadline no longer applies.
  static void header_complete();
  // The connection closes after this answer (a request whose body cannot be framed safely).
  static void close_after_answer();
  // When this thread's current request began to arrive (now outside a connection).
  static std::chrono::steady_clock::time_point request_started();

 private:
  bool process_and_close_socket(socket_t sock) override;

  ConnectionLimits limits_;
};

// A thread per connection, started when a connection finds no idle thread, up to a maximum;
// threads stay for the next connections. Beyond the maximum, connections wait in the queue.
// Active connections are counted apart: a connection becomes active with its first complete
// request header and stays so until it ends, and at most `max_active` are; the others wait
// before their first request is handled. Idle connections and requests still arriving take a
// thread but no slot, so they cannot starve the work. The bound is what it was with a fixed pool
// (16 threads): with all 40 clients of a test served at once, the client fell behind reading the
// answers and reused keep-alive sockets the server was already closing.
class ConnectionThreads : public httplib::TaskQueue {
 public:
  ConnectionThreads(std::size_t max_threads, std::size_t max_active)
      : max_threads_(max_threads), max_active_(max_active) {}
  void enqueue(std::function<void()> task) override;
  void shutdown() override;

  // This thread's connection has a complete request: makes it active, waiting for a slot.
  static void activate();
  // Gives the slot back: when the connection ends, or when a request is cut off for arriving too
  // slowly (what follows it will not be handled).
  static void deactivate();

 private:
  void work();

  const std::size_t max_threads_, max_active_;
  std::mutex mutex_;
  std::condition_variable ready_, slot_free_;
  std::deque<std::function<void()>> tasks_;
  std::vector<std::thread> threads_;
  std::size_t idle_ = 0;    // threads waiting for a task, counted from their start
  std::size_t active_ = 0;  // active connections
  bool stopping_ = false;
};

}  // namespace lapmesh::server
