#pragma once
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "server/net/httplib.h"

namespace lapmesh::server::net {

// The kinds of slot that bound what the worker threads do at once (ConnectionThreads).
enum class Slot { large_body, work };

// A thread per request being handled, started when a request finds no idle thread, up to a
// maximum; threads stay for the next requests. Beyond the maximum, requests wait in the queue.
// A few more threads are reserved for the probes (health, metrics: HttpServer), which take
// nothing else and never wait behind the others: every ordinary thread may be held by a request
// waiting for a slot or for its client's bytes, and a probe must still be answered at once.
// Two kinds of slot bound what the threads do at once, so that neither waits for the other:
// `work`, taken once a request's body is read, for computing its answer (CPU, memory), and
// `large_body`, for reading a body over 64 KiB (memory; a body trickling in holds one until it
// is cut off). Small requests, the page's, never wait behind uploads. A request waits for a slot
// a bounded time (http/router.cpp: then a 503 with Retry-After), so that requests piling up
// behind busy slots give back their threads. A request takes and gives back its slots through
// its RequestContext (request_context.h), which gives back what it holds when the request ends.
class ConnectionThreads : public httplib::TaskQueue {
 public:
  ConnectionThreads(std::size_t max_threads, std::size_t reserved_threads, std::size_t max_working,
                    std::size_t max_large_bodies, std::function<void()> before_shutdown)
      : queues_{Queue(max_threads), Queue(reserved_threads)},
        max_{max_large_bodies, max_working},
        before_shutdown_(std::move(before_shutdown)) {}
  // httplib's: its accept loop hands a new connection over (HttpServer::process_and_close_socket,
  // which gives it to the poller). Run at once on the accept thread: queued, a new connection
  // waited behind the requests holding every thread, and so did a probe sent on it.
  void enqueue(std::function<void()> task) override { task(); }
  // A request whose header is complete (the poller), for an ordinary thread.
  void enqueue_request(std::function<void()> task);
  // A probe's request, for the reserved threads.
  void enqueue_probe(std::function<void()> task);
  void shutdown() override;

  // Takes a slot of this kind, waiting for one up to `patience`; false if none came free by then.
  bool acquire(Slot slot, std::chrono::steady_clock::duration patience =
                              std::chrono::steady_clock::duration::max());
  // Gives back one taken.
  void release(Slot slot);

 private:
  // The tasks of one kind of thread (ordinary, reserved) and the threads that take them.
  struct Queue {
    explicit Queue(std::size_t max) : max_threads(max) {}
    const std::size_t max_threads;
    std::deque<std::function<void()>> tasks;
    std::size_t threads = 0;
    std::size_t idle = 0;  // threads waiting for a task, counted from their start
    std::condition_variable ready;
  };

  void push(Queue& queue, std::function<void()> task);
  void work(Queue& queue);

  Queue queues_[2];  // ordinary, reserved
  const std::size_t max_[2];
  const std::function<void()> before_shutdown_;
  std::mutex mutex_;
  std::condition_variable slot_free_;
  std::vector<std::thread> threads_;
  std::size_t active_[2] = {0, 0};  // slots held, per kind
  bool stopping_ = false;
};

}  // namespace lapmesh::server::net
