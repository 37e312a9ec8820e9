#include "server/net/connection_threads.h"

#include <system_error>

namespace lapmesh::server::net {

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
  if (before_shutdown_) before_shutdown_();  // nothing more is dispatched to this pool
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  ready_.notify_all();
  slot_free_.notify_all();
  // httplib enqueues nothing after calling shutdown, nor the poller once detached: threads_ no
  // longer changes.
  for (std::thread& thread : threads_) thread.join();
}

bool ConnectionThreads::acquire(Slot slot, std::chrono::steady_clock::duration patience) {
  const auto kind = static_cast<std::size_t>(slot);
  std::unique_lock lock(mutex_);
  const auto free = [this, kind] { return active_[kind] < max_[kind] || stopping_; };
  if (patience == std::chrono::steady_clock::duration::max())
    slot_free_.wait(lock, free);
  else if (!slot_free_.wait_for(lock, patience, free))
    return false;
  ++active_[kind];
  return true;
}

void ConnectionThreads::release(Slot slot) {
  {
    std::lock_guard lock(mutex_);
    --active_[static_cast<std::size_t>(slot)];
  }
  slot_free_.notify_all();  // waiters of both kinds share the condition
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
    task();  // a request's RequestContext gives back its slots when the request ends
    lock.lock();
    ++idle_;
  }
}

}  // namespace lapmesh::server::net
