#pragma once
// The working memory of what runs now, beside the cache (cache.h): the running spectrum jobs and
// the uploads being parsed reserve their estimated peak here before they allocate it, against
// one limit (--job-memory-mb). A reservation that does not fit beside the held ones waits; one
// alone always fits (callers refuse, before reserving, what is larger than the whole limit).
#include <array>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <optional>

namespace lapmesh::server {

class MemoryBudget {
 public:
  // What a reservation is for, reported apart in /metrics.
  enum class Use { job, upload };

  explicit MemoryBudget(std::size_t limit_bytes) : limit_(limit_bytes) {}
  std::size_t limit() const { return limit_; }
  // Bytes reserved now, for one use or for all.
  std::size_t reserved(Use use) const;
  std::size_t reserved() const;

  // Held bytes, given back when it is destroyed.
  class Reservation {
   public:
    Reservation(MemoryBudget& budget, Use use, std::size_t bytes)
        : budget_(&budget), use_(use), bytes_(bytes) {}
    Reservation(Reservation&& other) noexcept
        : budget_(other.budget_), use_(other.use_), bytes_(other.bytes_) {
      other.budget_ = nullptr;
    }
    Reservation(const Reservation&) = delete;
    Reservation& operator=(const Reservation&) = delete;
    Reservation& operator=(Reservation&& other) noexcept {
      if (this != &other) {
        if (budget_) budget_->release(use_, bytes_);
        budget_ = other.budget_, use_ = other.use_, bytes_ = other.bytes_;
        other.budget_ = nullptr;
      }
      return *this;
    }
    ~Reservation();

   private:
    MemoryBudget* budget_;
    Use use_;
    std::size_t bytes_;
  };

  // Reserves `bytes` once they fit beside what is reserved (at once when nothing is). Until then
  // it calls `keep_waiting` every 100 ms: false gives up (nullopt: nothing reserved); what it
  // throws (a cancelled job) goes through.
  std::optional<Reservation> reserve(Use use, std::size_t bytes,
                                     const std::function<bool()>& keep_waiting);

 private:
  void release(Use use, std::size_t bytes);

  const std::size_t limit_;
  mutable std::mutex mutex_;
  std::condition_variable freed_;
  std::array<std::size_t, 2> reserved_{};  // by Use
};

}  // namespace lapmesh::server
