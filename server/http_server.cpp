#include "server/http_server.h"

#include <sys/socket.h>

#include <system_error>

namespace lapmesh::server {
namespace {

// The pool this thread works for (null outside one), and whether its connection holds a slot.
thread_local ConnectionThreads* current_pool = nullptr;
thread_local bool holds_slot = false;

}  // namespace

HttpServer::HttpServer(const ConnectionLimits& limits) {
  new_task_queue = [limits] {
    return new ConnectionThreads(limits.max_threads, limits.max_active_connections);
  };
  // Small answers go out at once: with Nagle's algorithm and the client's delayed ACK every
  // keep-alive answer waited for the ACK timer.
  set_tcp_nodelay(true);
  set_read_timeout(limits.read_timeout_seconds);
  set_write_timeout(limits.write_timeout_seconds);
  // Idle sockets give their threads back after this. Clients reuse an idle socket for less than
  // the Keep-Alive timeout they are told (undici: 2 s less); the margin must also cover a busy
  // client's delay in reading an answer, so it stays at 5 s.
  set_keep_alive_timeout(limits.idle_seconds);
  set_keep_alive_max_count(10000);  // a slider or a benchmark keeps one connection busy
}

bool HttpServer::set_backlog(int backlog) {
  const int socket = svr_sock_;
  return socket >= 0 && ::listen(socket, backlog) == 0;
}

void ConnectionThreads::enqueue(std::function<void()> task) {
  std::lock_guard lock(mutex_);
  tasks_.push_back(std::move(task));
  if (idle_ < tasks_.size() && threads_.size() < max_threads_) {
    try {
      threads_.emplace_back([this] { work(); });
      ++idle_;
    } catch (const std::system_error&) {
      // No more threads from the system: the task waits for one of the running threads.
    }
  }
  ready_.notify_one();
}

void ConnectionThreads::shutdown() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  ready_.notify_all();
  slot_free_.notify_all();
  // httplib enqueues nothing after calling shutdown: threads_ no longer changes.
  for (std::thread& thread : threads_) thread.join();
}

void ConnectionThreads::activate() {
  ConnectionThreads* pool = current_pool;
  if (!pool || holds_slot) return;
  std::unique_lock lock(pool->mutex_);
  pool->slot_free_.wait(lock, [pool] { return pool->active_ < pool->max_active_ || pool->stopping_; });
  ++pool->active_;
  holds_slot = true;
}

void ConnectionThreads::deactivate() {
  ConnectionThreads* pool = current_pool;
  if (!pool || !holds_slot) return;
  {
    std::lock_guard lock(pool->mutex_);
    --pool->active_;
  }
  holds_slot = false;
  pool->slot_free_.notify_one();
}

void ConnectionThreads::work() {
  current_pool = this;
  std::unique_lock lock(mutex_);
  for (;;) {
    ready_.wait(lock, [this] { return stopping_ || !tasks_.empty(); });
    if (tasks_.empty()) return;  // stopping, and every accepted connection was served
    std::function<void()> task = std::move(tasks_.front());
    tasks_.pop_front();
    --idle_;
    lock.unlock();
    task();
    deactivate();
    lock.lock();
    ++idle_;
  }
}

}  // namespace lapmesh::server
