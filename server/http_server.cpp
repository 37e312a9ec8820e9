#include "server/http_server.h"

#include <sys/socket.h>

#include <system_error>

namespace lapmesh::server {

HttpServer::HttpServer(const ConnectionLimits& limits) {
  const std::size_t max_threads = limits.max_threads;
  new_task_queue = [max_threads] { return new ConnectionThreads(max_threads); };
  // Small answers go out at once: with Nagle's algorithm and the client's delayed ACK every
  // keep-alive answer waited for the ACK timer.
  set_tcp_nodelay(true);
  set_read_timeout(limits.read_timeout_seconds);
  set_write_timeout(limits.write_timeout_seconds);
  // Short, so idle sockets give their threads back soon. Clients see it in the Keep-Alive header
  // (undici reuses a socket for the timeout minus 2 s; browsers retry a request on a socket the
  // server closed).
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
  // httplib enqueues nothing after calling shutdown: threads_ no longer changes.
  for (std::thread& thread : threads_) thread.join();
}

void ConnectionThreads::work() {
  std::unique_lock lock(mutex_);
  for (;;) {
    ready_.wait(lock, [this] { return stopping_ || !tasks_.empty(); });
    if (tasks_.empty()) return;  // stopping, and every accepted connection was served
    std::function<void()> task = std::move(tasks_.front());
    tasks_.pop_front();
    --idle_;
    lock.unlock();
    task();
    lock.lock();
    ++idle_;
  }
}

}  // namespace lapmesh::server
