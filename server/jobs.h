#pragma once
// Background jobs (eigensolves) on a worker pool of their own, so long work never occupies the
// HTTP threads. Submitting work under a key that a queued or running job already has returns
// that job: identical concurrent requests share one computation.
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace lapmesh::server {

enum class JobState { queued, running, done, failed, cancelled };
const char* to_string(JobState state);

struct JobSnapshot {
  std::string id;
  JobState state = JobState::queued;
  double progress = 0.0;
  int pairs = 0;  // eigenpairs readable at result_url now (partial while running, 0 if it failed)
  std::string message;
  std::string result_url;
};

// What a running job sees: it reports progress and hands the cancel flag to core, which throws
// Cancelled when it sees the flag set.
class JobControl {
 public:
  void progress(double fraction);
  // How many eigenpairs of the result can be read already (spectrum jobs; 0 for other work).
  void pairs(int count) { pairs_ = count; }
  const std::atomic<bool>& cancel_flag() const { return cancel_; }
  // The job's message when it ends well: what its client should know about the result.
  void note(std::string message) { note_ = std::move(message); }
  // While true, the job has a worker but waits to start (for job memory): it reports `queued`
  // with `message` saying what it waits for.
  void waiting(bool waiting) { waiting_ = waiting; }

 private:
  friend class JobQueue;
  std::string note_;  // touched by the job's worker thread only
  std::atomic<bool> cancel_{false};
  std::atomic<double> progress_{0.0};
  std::atomic<int> pairs_{0};
  std::atomic<bool> waiting_{false};
};

class JobQueue {
 public:
  JobQueue(int workers, std::size_t max_queued);
  ~JobQueue();  // cancels what is left and joins the workers
  JobQueue(const JobQueue&) = delete;
  JobQueue& operator=(const JobQueue&) = delete;

  // The work throws Cancelled when it sees the flag; any other exception fails the job with its
  // message. Throws ApiError 503 when max_queued jobs are already waiting.
  JobSnapshot submit(const std::string& key, const std::string& result_url,
                     std::function<void(JobControl&)> work);
  std::optional<JobSnapshot> find(const std::string& id) const;
  // Asks the job to stop (a queued one is cancelled at once); false for an unknown id.
  bool cancel(const std::string& id);
  // Cancels every live job whose key starts with the prefix (a deleted mesh's jobs).
  void cancel_prefix(const std::string& key_prefix);
  std::map<JobState, int> counts() const;
  // The bytes the table holds: every job's record (queued, running and finished), its strings
  // included; the work a live job captured is its own (its reservation, service.cpp).
  std::size_t table_bytes() const;

  // Finished jobs kept for pollers: at most this many, and at most this many bytes of records;
  // the oldest is forgotten first when either is reached.
  static constexpr std::size_t kFinishedKept = 1000;
  static constexpr std::size_t kFinishedBytes = 1 << 20;
  // A job's message (an exception's text, a note) is cut to this many bytes when it is set.
  static constexpr std::size_t kMessageBytes = 1024;

 private:
  struct Job {
    std::string id, key, result_url, message;
    JobState state = JobState::queued;
    std::function<void(JobControl&)> work;
    JobControl control;
  };
  JobSnapshot snapshot(const Job& job) const;
  static std::size_t record_bytes(const Job& job);
  void run_worker();
  // Moves the job to the finished records (mutex_ held) and forgets the oldest beyond the bounds.
  void finish(const std::shared_ptr<Job>& job);

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::size_t max_queued_;
  std::deque<std::shared_ptr<Job>> queue_;
  std::map<std::string, std::shared_ptr<Job>> jobs_;  // by id, finished ones kept for a while
  std::deque<std::string> finished_order_;
  std::size_t finished_bytes_ = 0;  // record_bytes of the jobs in finished_order_
  std::vector<std::thread> workers_;
};

}  // namespace lapmesh::server
