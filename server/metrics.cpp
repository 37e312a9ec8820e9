#include "server/metrics.h"

#include <unistd.h>

#include <array>
#include <cstdio>
#include <string_view>

namespace lapmesh::server {
namespace {

// The request line's method is whatever the client wrote: each new one would be a new label set
// (and text in the exposition). Methods beyond HTTP's own are counted as one.
std::string method_label(const std::string& method) {
  static constexpr std::array<std::string_view, 9> kKnown = {
      "GET", "HEAD", "POST", "PUT", "DELETE", "CONNECT", "OPTIONS", "TRACE", "PATCH"};
  for (std::string_view known : kKnown)
    if (method == known) return method;
  return "other";
}

// A label value in the exposition format: backslash, quote and newline escaped.
std::string escaped(const std::string& value) {
  std::string out;
  for (char c : value) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

std::string labels(const std::pair<std::string, std::string>& route) {
  return "method=\"" + escaped(route.first) + "\",route=\"" + escaped(route.second) + "\"";
}

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", value);
  return text;
}

// A metric family with one unlabelled sample: its HELP and TYPE lines and the sample.
std::string family(const char* name, const char* type, const char* help, const std::string& value) {
  return std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n" +
         name + " " + value + "\n";
}

}  // namespace

void Metrics::record(const std::string& method, const std::string& route, int status,
                     double seconds) {
  std::lock_guard lock(mutex_);
  const auto key = std::make_pair(method_label(method), route);
  ++requests_[key][status];
  Histogram& histogram = latency_[key];
  for (std::size_t i = 0; i < kBuckets.size(); ++i)
    if (seconds <= kBuckets[i]) ++histogram.counts[i];
  ++histogram.count;
  histogram.sum += seconds;
}

namespace {

// VmRSS: the second field of /proc/self/statm, in pages. 0 where there is no /proc.
std::size_t resident_bytes() {
  std::FILE* statm = std::fopen("/proc/self/statm", "r");
  if (!statm) return 0;
  unsigned long long size = 0, resident = 0;
  const bool read = std::fscanf(statm, "%llu %llu", &size, &resident) == 2;
  std::fclose(statm);
  return read ? static_cast<std::size_t>(resident) *
                    static_cast<std::size_t>(::sysconf(_SC_PAGESIZE))
              : 0;
}

}  // namespace

std::string Metrics::render(const CacheStats& cache, const std::map<JobState, int>& jobs,
                            const MemoryGauges& memory) const {
  std::string out;
  {
    std::lock_guard lock(mutex_);
    out +=
        "# HELP lapmesh_http_requests_total HTTP requests by route and status.\n"
        "# TYPE lapmesh_http_requests_total counter\n";
    for (const auto& [route, by_status] : requests_)
      for (const auto& [status, count] : by_status)
        out += "lapmesh_http_requests_total{" + labels(route) + ",status=\"" +
               std::to_string(status) + "\"} " + std::to_string(count) + "\n";
    out +=
        "# HELP lapmesh_http_request_duration_seconds Time from routing to response.\n"
        "# TYPE lapmesh_http_request_duration_seconds histogram\n";
    for (const auto& [route, histogram] : latency_) {
      const std::string name = "lapmesh_http_request_duration_seconds";
      for (std::size_t i = 0; i < kBuckets.size(); ++i)
        out += name + "_bucket{" + labels(route) + ",le=\"" + number(kBuckets[i]) + "\"} " +
               std::to_string(histogram.counts[i]) + "\n";
      out += name + "_bucket{" + labels(route) + ",le=\"+Inf\"} " +
             std::to_string(histogram.count) + "\n";
      out += name + "_sum{" + labels(route) + "} " + number(histogram.sum) + "\n";
      out += name + "_count{" + labels(route) + "} " + std::to_string(histogram.count) + "\n";
    }
  }
  const double lookups = static_cast<double>(cache.hits + cache.misses);
  out += family("lapmesh_cache_bytes", "gauge", "Bytes held by the in-memory cache.",
                std::to_string(cache.bytes));
  out += family("lapmesh_cache_budget_bytes", "gauge", "The cache's byte budget (--cache-mb).",
                std::to_string(cache.budget));
  out += family("lapmesh_cache_entries", "gauge", "Entries in the cache.",
                std::to_string(cache.entries));
  out += family("lapmesh_cache_hits_total", "counter", "Cache lookups that found their entry.",
                std::to_string(cache.hits));
  out += family("lapmesh_cache_misses_total", "counter", "Cache lookups that did not.",
                std::to_string(cache.misses));
  out += family("lapmesh_cache_evictions_total", "counter",
                "Entries evicted to stay within the budget.", std::to_string(cache.evictions));
  out += family("lapmesh_cache_hit_ratio", "gauge", "Hits over lookups since start.",
                number(lookups > 0 ? cache.hits / lookups : 0.0));
  out += family("lapmesh_process_resident_bytes", "gauge", "The server's resident memory (VmRSS).",
                std::to_string(resident_bytes()));
  // The memory account's gauges (docs/http-api.md, "The memory account").
  const struct {
    const char* name;
    const char* help;
    std::size_t bytes;
  } memory_gauges[] = {
      {"lapmesh_job_memory_reserved_bytes", "Working memory reserved by running spectrum jobs.",
       memory.job_reserved_bytes},
      {"lapmesh_upload_memory_reserved_bytes",
       "Working memory reserved by uploads being parsed (their estimated peak).",
       memory.upload_reserved_bytes},
      {"lapmesh_job_memory_limit_bytes", "The limit on both together (--job-memory-mb).",
       memory.job_limit_bytes},
      {"lapmesh_small_upload_memory_reserved_bytes",
       "Memory reserved by small uploads being parsed, from their own allowance.",
       memory.small_upload_reserved_bytes},
      {"lapmesh_small_upload_memory_limit_bytes",
       "The small uploads' allowance, inside the server's fixed constant.",
       memory.small_upload_limit_bytes},
      {"lapmesh_body_memory_reserved_bytes",
       "Memory reserved by request bodies over 64 KiB being received.", memory.body_reserved_bytes},
      {"lapmesh_body_memory_limit_bytes",
       "The limit on them together (twice --max-upload-mb, at least 64 MB).",
       memory.body_limit_bytes},
      {"lapmesh_jobs_table_bytes",
       "Bytes of the jobs' records: queued, running and the finished ones kept.",
       memory.jobs_table_bytes},
      {"lapmesh_store_index_bytes", "Bytes of the store's index of stored meshes.",
       memory.store_index_bytes},
      {"lapmesh_store_index_limit_bytes", "The limit on the store's index (--max-index-mb).",
       memory.store_index_limit_bytes},
  };
  for (const auto& gauge : memory_gauges)
    out += family(gauge.name, "gauge", gauge.help, std::to_string(gauge.bytes));
  out += "# HELP lapmesh_jobs Jobs known to the server by state.\n# TYPE lapmesh_jobs gauge\n";
  for (const auto& [state, count] : jobs)
    out += std::string("lapmesh_jobs{state=\"") + to_string(state) + "\"} " +
           std::to_string(count) + "\n";
  return out;
}

}  // namespace lapmesh::server
