#include "server/net/connection_threads.h"

#include <system_error>

namespace lapmesh::server::net {

void ConnectionThreads::enqueue_request(std::function<void()> task) {
  push(queues_[0], std::move(task));
}

void ConnectionThreads::enqueue_probe(std::function<void()> task) {
  push(queues_[1], std::move(task));
}

void ConnectionThreads::push(Queue& queue, std::function<void()> task) {
  std::lock_guard lock(mutex_);
  queue.tasks.push_back(std::move(task));
  if (queue.idle < queue.tasks.size() && queue.threads < queue.max_threads) {
    try {
      threads_.emplace_back([this, &queue] { work(queue); });
      ++queue.threads;
      ++queue.idle;
    } catch (const std::system_error&) {
      // No more threads from the system: the task waits for one of the running threads.
    }
  }
  queue.ready.notify_one();
}

void ConnectionThreads::shutdown() {
  if (before_shutdown_) before_shutdown_();  // nothing more is dispatched to this pool
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  for (Queue& queue : queues_) queue.ready.notify_all();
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

void ConnectionThreads::work(Queue& queue) {
  std::unique_lock lock(mutex_);
  for (;;) {
    queue.ready.wait(lock, [this, &queue] { return stopping_ || !queue.tasks.empty(); });
    if (queue.tasks.empty()) return;  // stopping, and every accepted connection was served
    std::function<void()> task = std::move(queue.tasks.front());
    queue.tasks.pop_front();
    --queue.idle;
    lock.unlock();
    task();  // a request's RequestContext gives back its slots when the request ends
    lock.lock();
    ++queue.idle;
  }
}

}  // namespace lapmesh::server::net
