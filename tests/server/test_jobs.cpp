// The server's job queue on its own: shared identical work, the queue limit, cancellation in
// every state, failures, and shutdown with work still running.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "lapmesh/error.h"
#include "server/api_error.h"
#include "server/jobs.h"

namespace lapmesh::server {
namespace {

using namespace std::chrono_literals;

// Waits (at most 20 s) until the job's state satisfies `done`; returns the last snapshot.
JobSnapshot wait_for(const JobQueue& jobs, const std::string& id,
                     const std::function<bool(const JobSnapshot&)>& done) {
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  for (;;) {
    const auto job = jobs.find(id);
    if (!job) throw std::logic_error("job " + id + " disappeared");
    if (done(*job) || std::chrono::steady_clock::now() > deadline) return *job;
    std::this_thread::sleep_for(2ms);
  }
}

JobSnapshot wait_for_state(const JobQueue& jobs, const std::string& id, JobState state) {
  return wait_for(jobs, id, [state](const JobSnapshot& job) { return job.state == state; });
}

// Work that runs until it is cancelled.
void until_cancelled(JobControl& control) {
  while (!control.cancel_flag()) std::this_thread::sleep_for(1ms);
  throw Cancelled();
}

TEST(JobQueue, IdenticalWorkSharesOneJobAndOtherWorkGetsItsOwn) {
  JobQueue jobs(1, 4);
  std::atomic<int> runs{0};
  auto counted = [&](JobControl& control) {
    ++runs;
    until_cancelled(control);
  };
  const JobSnapshot first = jobs.submit("spectrum/a/cotan/10", "/r", counted);
  const JobSnapshot again = jobs.submit("spectrum/a/cotan/10", "/r", counted);
  const JobSnapshot other = jobs.submit("spectrum/b/cotan/10", "/r", counted);
  EXPECT_EQ(first.id, again.id);
  EXPECT_NE(first.id, other.id);
  EXPECT_EQ(first.result_url, "/r");
  wait_for_state(jobs, first.id, JobState::running);
  EXPECT_EQ(runs, 1);
  jobs.cancel(first.id);
  EXPECT_EQ(wait_for_state(jobs, first.id, JobState::cancelled).state, JobState::cancelled);
  EXPECT_EQ(wait_for_state(jobs, other.id, JobState::running).state, JobState::running);
  jobs.cancel(other.id);
  wait_for_state(jobs, other.id, JobState::cancelled);
  EXPECT_EQ(runs, 2);
}

TEST(JobQueue, RefusesWorkBeyondTheQueueLimitWith503) {
  JobQueue jobs(1, 2);
  const JobSnapshot running = jobs.submit("a", "", until_cancelled);
  wait_for_state(jobs, running.id, JobState::running);  // the worker took it off the queue
  jobs.submit("b", "", until_cancelled);
  jobs.submit("c", "", until_cancelled);
  try {
    jobs.submit("d", "", until_cancelled);
    FAIL() << "a third queued job was accepted";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), 503);
    EXPECT_EQ(e.code(), "overloaded");
  }
  EXPECT_EQ(jobs.counts().at(JobState::queued), 2);
  EXPECT_EQ(jobs.counts().at(JobState::running), 1);
}

TEST(JobQueue, ACancelledQueuedJobNeverRuns) {
  JobQueue jobs(1, 4);
  std::atomic<bool> ran{false};
  const JobSnapshot blocker = jobs.submit("blocker", "", until_cancelled);
  wait_for_state(jobs, blocker.id, JobState::running);
  const JobSnapshot queued = jobs.submit("queued", "", [&](JobControl&) { ran = true; });
  ASSERT_TRUE(jobs.cancel(queued.id));
  EXPECT_EQ(jobs.find(queued.id)->state, JobState::cancelled);  // at once, not when a worker frees
  jobs.cancel(blocker.id);
  wait_for_state(jobs, blocker.id, JobState::cancelled);
  // A later job runs on the freed worker; the cancelled one must still not have.
  const JobSnapshot later = jobs.submit("later", "", [](JobControl&) {});
  wait_for_state(jobs, later.id, JobState::done);
  EXPECT_FALSE(ran);
  EXPECT_FALSE(jobs.cancel("no-such-job"));
}

TEST(JobQueue, ReportsProgressFailureAndSuccess) {
  JobQueue jobs(2, 4);
  std::atomic<bool> release{false};
  const JobSnapshot working = jobs.submit("work", "", [&](JobControl& control) {
    control.progress(0.25);
    control.pairs(7);
    while (!release) std::this_thread::sleep_for(1ms);
    control.progress(2.0);  // clamped to 1
  });
  const JobSnapshot mid =
      wait_for(jobs, working.id, [](const JobSnapshot& j) { return j.pairs == 7; });
  EXPECT_EQ(mid.state, JobState::running);
  EXPECT_DOUBLE_EQ(mid.progress, 0.25);
  release = true;
  const JobSnapshot done = wait_for_state(jobs, working.id, JobState::done);
  EXPECT_DOUBLE_EQ(done.progress, 1.0);
  EXPECT_EQ(done.pairs, 7);

  const JobSnapshot failing = jobs.submit("fail", "", [](JobControl& control) {
    control.pairs(3);
    throw SolverError("the factorisation failed");
  });
  const JobSnapshot failed = wait_for_state(jobs, failing.id, JobState::failed);
  EXPECT_EQ(failed.message, "the factorisation failed");
  EXPECT_EQ(failed.pairs, 0);  // a failed job's partial result is gone
  // The same key after a failure is new work, not the failed job.
  EXPECT_NE(jobs.submit("fail", "", [](JobControl&) {}).id, failing.id);
}

TEST(JobQueue, CancelPrefixStopsOnlyTheMatchingLiveJobs) {
  JobQueue jobs(3, 4);
  const JobSnapshot a1 = jobs.submit("spectrum/A/cotan/5", "", until_cancelled);
  const JobSnapshot a2 = jobs.submit("spectrum/A/graph/5", "", until_cancelled);
  const JobSnapshot b = jobs.submit("spectrum/B/cotan/5", "", until_cancelled);
  for (const auto* job : {&a1, &a2, &b}) wait_for_state(jobs, job->id, JobState::running);
  jobs.cancel_prefix("spectrum/A/");
  EXPECT_EQ(wait_for_state(jobs, a1.id, JobState::cancelled).state, JobState::cancelled);
  EXPECT_EQ(wait_for_state(jobs, a2.id, JobState::cancelled).state, JobState::cancelled);
  std::this_thread::sleep_for(20ms);
  EXPECT_EQ(jobs.find(b.id)->state, JobState::running);
  jobs.cancel(b.id);
  wait_for_state(jobs, b.id, JobState::cancelled);
}

TEST(JobQueue, DestructionCancelsRunningWorkAndJoinsTheWorkers) {
  std::atomic<bool> saw_cancel{false};
  {
    JobQueue jobs(1, 4);
    const JobSnapshot job = jobs.submit("long", "", [&](JobControl& control) {
      while (!control.cancel_flag()) std::this_thread::sleep_for(1ms);
      saw_cancel = true;
      throw Cancelled();
    });
    wait_for_state(jobs, job.id, JobState::running);
  }  // would hang here if the running work were not told to stop
  EXPECT_TRUE(saw_cancel);
}

TEST(JobQueue, KeepsAtMostAThousandFinishedJobsWhileOneRunsOldestFirst) {
  // Jobs cancelled while queued finish without a worker: they too count against the bound.
  JobQueue jobs(1, 4);
  const JobSnapshot running = jobs.submit("long", "/r", until_cancelled);
  wait_for_state(jobs, running.id, JobState::running);
  std::vector<std::string> ids;
  for (int i = 0; i < 1500; ++i) {
    ids.push_back(jobs.submit("queued/" + std::to_string(i), "/r", until_cancelled).id);
    ASSERT_TRUE(jobs.cancel(ids.back()));
    ASSERT_LE(jobs.counts().at(JobState::cancelled), 1000) << "after " << i + 1 << " cycles";
  }
  EXPECT_FALSE(jobs.find(ids.front()));  // the oldest went first
  EXPECT_FALSE(jobs.find(ids[499]));
  EXPECT_TRUE(jobs.find(ids[500]));
  EXPECT_TRUE(jobs.find(ids.back()));
  EXPECT_EQ(jobs.find(running.id)->state, JobState::running);  // live jobs are never forgotten
  jobs.cancel(running.id);
}

TEST(JobQueue, FinishedJobsAreBoundedInBytesTooTheirMessagesCut) {
  // A failure's message is whatever its exception said: 64 KiB each would have held 64 MB in
  // the thousand records kept.
  JobQueue jobs(1, 4);
  const std::string huge(64 * 1024, 'x');
  std::vector<std::string> ids;
  for (int i = 0; i < 1000; ++i) {
    ids.push_back(jobs.submit("fails/" + std::to_string(i), "/r",
                              [&huge](JobControl&) { throw std::runtime_error("é" + huge); })
                      .id);
    wait_for_state(jobs, ids.back(), JobState::failed);
    ASSERT_LE(jobs.table_bytes(), JobQueue::kFinishedBytes) << "after " << i + 1 << " jobs";
  }
  const JobSnapshot last = *jobs.find(ids.back());
  EXPECT_LE(last.message.size(), JobQueue::kMessageBytes);
  EXPECT_EQ(last.message.rfind("éxxx", 0), 0u);  // cut at its end, a character kept whole
  EXPECT_EQ(last.message.substr(last.message.size() - 3), "\u2026");
  // The byte bound, reached before the count, forgot the oldest first.
  EXPECT_FALSE(jobs.find(ids.front()));
  EXPECT_TRUE(jobs.find(ids.back()));
  const int kept = jobs.counts().at(JobState::failed);
  EXPECT_LT(kept, 1000);
  EXPECT_GT(kept, 500);  // each record holds about its message: the bound is not far below
  EXPECT_TRUE(jobs.find(ids[ids.size() - static_cast<std::size_t>(kept)]));
  EXPECT_FALSE(jobs.find(ids[ids.size() - static_cast<std::size_t>(kept) - 1]));
  EXPECT_GT(jobs.table_bytes(), static_cast<std::size_t>(kept) * JobQueue::kMessageBytes);
}

}  // namespace
}  // namespace lapmesh::server
