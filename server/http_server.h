#pragma once
// How `lapmesh serve` treats connections (README "Reliability"). cpp-httplib serves each
// connection on one thread from accept to close, keep-alive included, so the number of threads
// bounds the clients served at once, and a client that holds a connection without finishing a
// request holds a thread. The settings here keep that cheap: TCP_NODELAY, short read and idle
// deadlines, threads started as connections arrive, a deep listen queue.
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
  std::size_t max_threads = 256;   // connections served at once; more wait for a thread
  int read_timeout_seconds = 3;    // longest wait for the next bytes of a request
  int write_timeout_seconds = 5;   // longest wait for the client to take more of an answer
  int idle_seconds = 3;            // an idle connection (new or between requests) is closed
  int backlog = 1024;              // connections the kernel queues before accept()
};

// httplib's server with the listen queue settable (its own is fixed at 5).
class HttpServer : public httplib::Server {
 public:
  explicit HttpServer(const ConnectionLimits& limits = {});
  // Call after bind_to_port / bind_to_any_port. Linux applies a second listen() to the bound
  // socket as a new queue length.
  bool set_backlog(int backlog);
};

// A thread per connection, started when a connection finds no idle thread, up to a maximum;
// threads stay for the next connections. Beyond the maximum, connections wait in the queue.
class ConnectionThreads : public httplib::TaskQueue {
 public:
  explicit ConnectionThreads(std::size_t max_threads) : max_threads_(max_threads) {}
  void enqueue(std::function<void()> task) override;
  void shutdown() override;

 private:
  void work();

  const std::size_t max_threads_;
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> tasks_;
  std::vector<std::thread> threads_;
  std::size_t idle_ = 0;  // threads waiting for a task, counted from their start
  bool stopping_ = false;
};

}  // namespace lapmesh::server
