#pragma once
// How `lapmesh serve` treats connections (README "Reliability"). cpp-httplib serves each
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
#include <thread>
#include <vector>

#include "server/client_watch.h"
#include "server/http_routes.h"  // includes httplib.h after Eigen

namespace lapmesh::server {

struct ConnectionLimits {
  std::size_t max_connections = 4096;       // open connections held (the oldest idle one yields)
  std::size_t max_threads = 256;            // requests worked on at once, waiting ones included
  std::size_t max_active_connections = 16;  // requests past their header at once; more wait
  int read_timeout_seconds = 3;             // longest wait for the next bytes of a request's body
  int write_timeout_seconds = 5;            // longest wait for the client to take more of an answer
  int idle_seconds = 5;  // an idle connection is closed (the Keep-Alive timeout told)
  // Between requests, a connection stays open this much past the Keep-Alive timeout it was
  // told: clients reuse an idle socket until shortly before that timeout (undici: 1 s), counted
  // from when they read the answer, and a client late in reading one (a busy page, a loaded
  // test) would otherwise send its next request into a socket the server is closing.
  int keep_alive_grace_seconds = 3;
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

// A thread per request being worked on, started when a request finds no idle thread, up to a
// maximum; threads stay for the next requests. Beyond the maximum, requests wait in the queue.
// Active requests are counted apart: a request becomes active with its complete header (the
// pre-routing handler calls activate()) and stays so until its answer is sent, and at most
// `max_active` are; the others wait before they are handled.
class ConnectionThreads : public httplib::TaskQueue {
 public:
  ConnectionThreads(std::size_t max_threads, std::size_t max_active,
                    std::function<void()> before_shutdown)
      : max_threads_(max_threads),
        max_active_(max_active),
        before_shutdown_(std::move(before_shutdown)) {}
  void enqueue(std::function<void()> task) override;
  void shutdown() override;

  // This thread's request has a complete header: makes it active, waiting for a slot.
  static void activate();
  // Gives the slot back: when the answer is sent, or when a request is cut off for arriving too
  // slowly (what follows it will not be handled).
  static void deactivate();

 private:
  void work();

  const std::size_t max_threads_, max_active_;
  const std::function<void()> before_shutdown_;
  std::mutex mutex_;
  std::condition_variable ready_, slot_free_;
  std::deque<std::function<void()>> tasks_;
  std::vector<std::thread> threads_;
  std::size_t idle_ = 0;    // threads waiting for a task, counted from their start
  std::size_t active_ = 0;  // active requests
  bool stopping_ = false;
};

}  // namespace lapmesh::server
