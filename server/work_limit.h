#pragma once
// Bounds the time one synchronous request may compute (classical smoothing, ARAP): each such
// request holds a Budget whose flag core's iterative loops poll; a watchdog thread raises the
// flag when the deadline passes, and stop_all() raises every flag (shutdown). Long work that is
// meant to be long (eigensolves) runs as a job instead.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <list>
#include <mutex>
#include <thread>

namespace lapmesh::server {

class WorkLimit {
 public:
  explicit WorkLimit(double max_seconds);
  ~WorkLimit();
  WorkLimit(const WorkLimit&) = delete;
  WorkLimit& operator=(const WorkLimit&) = delete;

  // Registered for as long as it lives; hand flag() to core as its cancel flag.
  class Budget {
   public:
    explicit Budget(WorkLimit& limit);
    ~Budget();
    Budget(const Budget&) = delete;
    Budget& operator=(const Budget&) = delete;
    // Raised once the request must stop; others may raise it too (the client leaving).
    std::atomic<bool>* flag() const { return &entry_->flag; }

   private:
    struct Entry {
      std::chrono::steady_clock::time_point deadline;
      std::atomic<bool> flag{false};
    };
    friend class WorkLimit;
    WorkLimit& limit_;
    std::list<Entry>::iterator entry_;
  };

  double max_seconds() const { return max_seconds_; }
  // Raises the flag of every budget, now and from now on (the server is shutting down).
  void stop_all();

 private:
  void watch();

  const double max_seconds_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::list<Budget::Entry> entries_;
  bool stopping_ = false, closing_ = false;
  std::thread watchdog_;
};

}  // namespace lapmesh::server
