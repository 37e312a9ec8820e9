#include "server/jobs.h"

#include <algorithm>
#include <random>

#include "lapmesh/error.h"
#include "server/api_error.h"
#include "server/held_bytes.h"

namespace lapmesh::server {
namespace {

bool is_live(JobState state) { return state == JobState::queued || state == JobState::running; }

std::string random_job_id() {
  static std::mutex mutex;
  static std::mt19937_64 engine{std::random_device{}()};
  std::lock_guard lock(mutex);
  static const char hex[] = "0123456789abcdef";
  std::string id;
  for (int part = 0; part < 2; ++part) {
    std::uint64_t bits = engine();
    for (int i = 0; i < 16; ++i, bits >>= 4) id += hex[bits & 15];
  }
  return id;
}

}  // namespace

const char* to_string(JobState state) {
  switch (state) {
    case JobState::queued:
      return "queued";
    case JobState::running:
      return "running";
    case JobState::done:
      return "done";
    case JobState::failed:
      return "failed";
    case JobState::cancelled:
      return "cancelled";
  }
  return "unknown";
}

void JobControl::progress(double fraction) { progress_ = std::clamp(fraction, 0.0, 1.0); }

JobQueue::JobQueue(int workers, std::size_t max_queued) : max_queued_(max_queued) {
  for (int i = 0; i < workers; ++i) workers_.emplace_back([this] { run_worker(); });
}

JobQueue::~JobQueue() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    for (auto& [id, job] : jobs_) job->control.cancel_ = true;
  }
  wake_.notify_all();
  for (std::thread& worker : workers_) worker.join();
}

JobSnapshot JobQueue::snapshot(const Job& job) const {
  const double progress = job.state == JobState::done ? 1.0 : job.control.progress_.load();
  const bool waiting = job.state == JobState::running && job.control.waiting_;
  return {job.id,
          waiting ? JobState::queued : job.state,
          progress,
          job.control.pairs_.load(),
          waiting ? std::string("waiting for job memory (--job-memory-mb)") : job.message,
          job.result_url};
}

JobSnapshot JobQueue::submit(const std::string& key, const std::string& result_url,
                             std::function<void(JobControl&)> work) {
  std::lock_guard lock(mutex_);
  for (const auto& [id, job] : jobs_)
    if (job->key == key && is_live(job->state) && !job->control.cancel_) return snapshot(*job);
  if (queue_.size() >= max_queued_)
    throw ApiError(api_errors::overloaded, std::to_string(queue_.size()) +
                                               " jobs are already queued (--max-queued-jobs); "
                                               "retry later");
  auto job = std::make_shared<Job>();
  job->id = random_job_id();
  job->key = key;
  job->result_url = result_url;
  job->work = std::move(work);
  jobs_[job->id] = job;
  queue_.push_back(job);
  wake_.notify_one();
  return snapshot(*job);
}

std::optional<JobSnapshot> JobQueue::find(const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return std::nullopt;
  return snapshot(*it->second);
}

bool JobQueue::cancel(const std::string& id) {
  std::lock_guard lock(mutex_);
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return false;
  Job& job = *it->second;
  job.control.cancel_ = true;
  if (job.state == JobState::queued) {
    job.state = JobState::cancelled;
    job.message = "cancelled before it started";
    std::erase(queue_, it->second);
    finish(it->second);  // no worker ends this one: the bounds hold here too
  }
  return true;
}

void JobQueue::cancel_prefix(const std::string& key_prefix) {
  std::vector<std::string> ids;
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, job] : jobs_)
      if (is_live(job->state) && job->key.rfind(key_prefix, 0) == 0) ids.push_back(id);
  }
  for (const std::string& id : ids) cancel(id);
}

std::map<JobState, int> JobQueue::counts() const {
  std::lock_guard lock(mutex_);
  std::map<JobState, int> counts;
  for (JobState state :
       {JobState::queued, JobState::running, JobState::done, JobState::failed, JobState::cancelled})
    counts[state] = 0;
  for (const auto& [id, job] : jobs_) ++counts[snapshot(*job).state];
  return counts;
}

std::size_t JobQueue::record_bytes(const Job& job) {
  // The record with the shared_ptr's control block (make_shared), its entry in jobs_ (a tree
  // node keyed by the id) and its id in finished_order_.
  constexpr std::size_t kBlocks =
      allocation_bytes(2 * sizeof(long) + sizeof(Job)) +
      allocation_bytes(4 * sizeof(void*) + sizeof(std::string) + sizeof(std::shared_ptr<Job>)) +
      sizeof(std::string);
  return kBlocks + 3 * string_heap_bytes(job.id) + string_heap_bytes(job.key) +
         string_heap_bytes(job.result_url) + string_heap_bytes(job.message) +
         string_heap_bytes(job.control.note_);
}

std::size_t JobQueue::table_bytes() const {
  std::lock_guard lock(mutex_);
  std::size_t bytes = 0;
  for (const auto& [id, job] : jobs_) bytes += record_bytes(*job);
  return bytes;
}

void JobQueue::finish(const std::shared_ptr<Job>& job) {
  job->message = capped_utf8(std::move(job->message), kMessageBytes);
  job->control.note_.clear();
  job->control.note_.shrink_to_fit();
  finished_order_.push_back(job->id);
  finished_bytes_ += record_bytes(*job);
  while (finished_order_.size() > kFinishedKept ||
         (finished_bytes_ > kFinishedBytes && finished_order_.size() > 1)) {
    const auto oldest = jobs_.find(finished_order_.front());
    finished_bytes_ -= record_bytes(*oldest->second);
    jobs_.erase(oldest);
    finished_order_.pop_front();
  }
}

void JobQueue::run_worker() {
  for (;;) {
    std::shared_ptr<Job> job;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      job = queue_.front();
      queue_.pop_front();
      job->state = JobState::running;
    }
    JobState outcome = JobState::done;
    std::string message;
    try {
      job->work(job->control);
      message = std::move(job->control.note_);
    } catch (const Cancelled&) {
      outcome = JobState::cancelled;
      message = "cancelled";
    } catch (const std::bad_alloc&) {
      outcome = JobState::failed;
      message = "out of memory";
    } catch (const std::exception& e) {
      outcome = JobState::failed;
      message = e.what();
    }
    std::lock_guard lock(mutex_);
    if (outcome != JobState::done) job->control.pairs_ = 0;  // its partial result is gone
    job->state = outcome;
    job->message = message;
    job->work = nullptr;  // release what the work captured
    finish(job);
  }
}

}  // namespace lapmesh::server
