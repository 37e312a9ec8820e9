// Where `lapmesh info` spends its time: reading the file's bytes, parsing them (read_mesh, with
// its validation), both as read_mesh_file does them (for an OBJ, together), cleaning (clean_mesh:
// weld and drop) and the report (mesh_report), each the best of REPEATS runs in wall seconds and in
// the process's CPU seconds (all threads; on a shared machine the wall time of a one-thread step is
// nearer its CPU time than its quiet wall time), printed as one JSON line with the parse rate in
// MB/s and the load average before and after. bench/run_read_bench.sh runs it beside `lapmesh info`
// of two builds.
//
//   build/bench/bench_read MESH [REPEATS]
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "io/formats_internal.h"
#include "lapmesh/clean.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/report.h"
#include "lapmesh/tuning.h"

namespace {

double load_average() {
  std::ifstream in("/proc/loadavg");
  double load = -1;
  in >> load;
  return load;
}

double cpu_seconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// The best of the runs, and the first: the first run's blocks are all fresh pages, each cleared
// by the kernel on its first touch, as in a `lapmesh info` process; later runs may reuse blocks
// the C library kept from the runs before.
struct Best {
  double wall = 1e300, cpu = 1e300;
  double first_wall = 0, first_cpu = 0;
};

template <typename F>
Best best_seconds(int repeats, F&& work) {
  Best best;
  for (int i = 0; i < repeats; ++i) {
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = cpu_seconds();
    work();
    const double cpu = cpu_seconds() - cpu_start;
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (i == 0) {
      best.first_wall = wall;
      best.first_cpu = cpu;
    }
    best.cpu = std::min(best.cpu, cpu);
    best.wall = std::min(best.wall, wall);
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  lapmesh::tune_process();  // as the CLI does: see lapmesh/tuning.h
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s MESH [REPEATS]\n", argv[0]);
    return 2;
  }
  const std::string path = argv[1];
  const int repeats = argc > 2 ? std::max(1, std::atoi(argv[2])) : 5;
  const double load_before = load_average();
  lapmesh::io::FileBuffer file_buffer;  // as read_mesh_file reads it
  const Best file =
      best_seconds(repeats, [&] { file_buffer = lapmesh::io::read_file_buffer(path); });
  const std::string_view bytes = file_buffer.bytes();
  lapmesh::Mesh raw;
  const Best parse = best_seconds(repeats, [&] { raw = lapmesh::read_mesh(bytes, path); });
  lapmesh::Mesh cleaned;
  // read_mesh_file as `lapmesh info` calls it (an OBJ read a window at a time by each thread, other
  // formats as the two steps above).
  const Best read = best_seconds(repeats, [&] { raw = lapmesh::read_mesh_file(path); });
  lapmesh::CleaningStats stats;
  const Best clean = best_seconds(repeats, [&] { cleaned = lapmesh::clean_mesh(raw, &stats, {}); });
  lapmesh::MeshReport report;
  const Best report_time =
      best_seconds(repeats, [&] { report = lapmesh::mesh_report(cleaned, stats); });
  const double mb = static_cast<double>(bytes.size()) / 1e6;
  std::printf(
      "{\"mesh\": \"%s\", \"megabytes\": %.1f, \"vertices\": %d, \"faces\": %d, "
      "\"file_s\": %.4f, \"parse_s\": %.4f, \"parse_cpu_s\": %.4f, \"parse_mb_per_s\": %.0f, "
      "\"read_s\": %.4f, \"read_cpu_s\": %.4f, "
      "\"clean_s\": %.4f, \"clean_cpu_s\": %.4f, \"report_s\": %.4f, \"report_cpu_s\": %.4f, "
      "\"first\": {\"file_s\": %.4f, \"file_cpu_s\": %.4f, \"parse_s\": %.4f, \"parse_cpu_s\": "
      "%.4f, \"read_s\": %.4f, \"read_cpu_s\": %.4f, "
      "\"clean_s\": %.4f, \"clean_cpu_s\": %.4f, \"report_s\": %.4f, \"report_cpu_s\": %.4f}, "
      "\"repeats\": %d, \"load_before\": %.2f, \"load_after\": %.2f}\n",
      path.c_str(), mb, raw.vertex_count(), raw.face_count(), file.wall, parse.wall, parse.cpu,
      mb / parse.wall, read.wall, read.cpu, clean.wall, clean.cpu, report_time.wall,
      report_time.cpu, file.first_wall, file.first_cpu, parse.first_wall, parse.first_cpu,
      read.first_wall, read.first_cpu, clean.first_wall, clean.first_cpu, report_time.first_wall,
      report_time.first_cpu, repeats, load_before, load_average());
  return 0;
}
