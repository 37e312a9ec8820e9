#pragma once
// Request counters and latency histograms, rendered with the cache and job gauges in the
// Prometheus text format for GET /metrics.
#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <utility>

#include "server/cache.h"
#include "server/jobs.h"

namespace lapmesh::server {

// Memory gauges beside the cache's: the process's resident set, the working memory reserved by
// running jobs and by uploads being parsed, and its limit (memory_budget.h); the small uploads'
// allowance apart (service.h, kSmallUploadAllowance).
struct MemoryGauges {
  std::size_t job_reserved_bytes = 0, upload_reserved_bytes = 0, job_limit_bytes = 0;
  std::size_t small_upload_reserved_bytes = 0, small_upload_limit_bytes = 0;
  std::size_t body_reserved_bytes = 0, body_limit_bytes = 0;  // bodies being received
  // The bounded tables outside the cache: the jobs' records and the store's index.
  std::size_t jobs_table_bytes = 0, store_index_bytes = 0, store_index_limit_bytes = 0;
};

class Metrics {
 public:
  // `route` is the route's template ("/api/meshes/{id}"), never the raw path, so the label set
  // stays small whatever clients send.
  void record(const std::string& method, const std::string& route, int status, double seconds);
  std::string render(const CacheStats& cache, const std::map<JobState, int>& jobs,
                     const MemoryGauges& memory = {}) const;

 private:
  static constexpr std::array<double, 12> kBuckets = {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                                      0.1,   0.25,   0.5,   1.0,  2.5,   10.0};
  struct Histogram {
    std::array<std::uint64_t, kBuckets.size()> counts{};
    std::uint64_t count = 0;
    double sum = 0.0;
  };
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, std::string>, std::map<int, std::uint64_t>> requests_;
  std::map<std::pair<std::string, std::string>, Histogram> latency_;
};

}  // namespace lapmesh::server
