#include "server/work_limit.h"

#include <algorithm>

namespace lapmesh::server {

WorkLimit::WorkLimit(double max_seconds)
    : max_seconds_(max_seconds), watchdog_([this] { watch(); }) {}

WorkLimit::~WorkLimit() {
  {
    std::lock_guard lock(mutex_);
    closing_ = true;
  }
  wake_.notify_all();
  watchdog_.join();
}

WorkLimit::Budget::Budget(WorkLimit& limit) : limit_(limit) {
  std::lock_guard lock(limit.mutex_);
  entry_ = limit.entries_.emplace(limit.entries_.end());
  entry_->deadline = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         std::chrono::duration<double>(limit.max_seconds_));
  entry_->flag = limit.stopping_;
  limit.wake_.notify_all();
}

WorkLimit::Budget::~Budget() {
  std::lock_guard lock(limit_.mutex_);
  limit_.entries_.erase(entry_);
}

void WorkLimit::stop_all() {
  std::lock_guard lock(mutex_);
  stopping_ = true;
  for (Budget::Entry& entry : entries_) entry.flag = true;
}

void WorkLimit::watch() {
  std::unique_lock lock(mutex_);
  while (!closing_) {
    const auto now = std::chrono::steady_clock::now();
    auto next = now + std::chrono::hours(1);
    for (Budget::Entry& entry : entries_) {
      if (entry.deadline <= now)
        entry.flag = true;
      else
        next = std::min(next, entry.deadline);
    }
    // Woken by a new budget (it may end first) or at the earliest deadline.
    wake_.wait_until(lock, next);
  }
}

}  // namespace lapmesh::server
