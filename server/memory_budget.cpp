#include "server/memory_budget.h"

#include <chrono>

namespace lapmesh::server {

std::size_t MemoryBudget::reserved(Use use) const {
  std::lock_guard lock(mutex_);
  return reserved_[static_cast<std::size_t>(use)];
}

std::size_t MemoryBudget::reserved() const {
  std::lock_guard lock(mutex_);
  return reserved_[0] + reserved_[1];
}

std::optional<MemoryBudget::Reservation> MemoryBudget::reserve(
    Use use, std::size_t bytes, const std::function<bool()>& keep_waiting) {
  std::unique_lock lock(mutex_);
  for (;;) {
    const std::size_t held = reserved_[0] + reserved_[1];
    if (held == 0 || held + bytes <= limit_) break;
    bool wait = false;
    {
      lock.unlock();  // the callback may take its own locks (a job's state)
      struct Relock {
        std::unique_lock<std::mutex>& lock;
        ~Relock() { lock.lock(); }
      } relock{lock};
      wait = keep_waiting();
    }
    if (!wait) return std::nullopt;
    freed_.wait_for(lock, std::chrono::milliseconds(100));
  }
  reserved_[static_cast<std::size_t>(use)] += bytes;
  return std::optional<Reservation>(std::in_place, *this, use, bytes);
}

void MemoryBudget::release(Use use, std::size_t bytes) {
  {
    std::lock_guard lock(mutex_);
    reserved_[static_cast<std::size_t>(use)] -= bytes;
  }
  freed_.notify_all();
}

MemoryBudget::Reservation::~Reservation() {
  if (budget_) budget_->release(use_, bytes_);
}

}  // namespace lapmesh::server
