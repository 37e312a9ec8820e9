// Where `lapmesh info` spends its time: reading the file's bytes, parsing them (read_mesh, with
// its validation), cleaning (clean_mesh: weld and drop) and the report (mesh_report), each the
// best of REPEATS runs, printed as one JSON line with the parse rate in MB/s and the load average
// before and after. bench/run_read_bench.sh runs it beside `lapmesh info` of two builds.
//
//   build/bench/bench_read MESH [REPEATS]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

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

template <typename F>
double best_seconds(int repeats, F&& work) {
  double best = 1e300;
  for (int i = 0; i < repeats; ++i) {
    const auto start = std::chrono::steady_clock::now();
    work();
    best = std::min(
        best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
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
  std::string bytes;
  const double file_s = best_seconds(repeats, [&] { bytes = lapmesh::read_file_bytes(path); });
  lapmesh::Mesh raw;
  const double parse_s = best_seconds(repeats, [&] { raw = lapmesh::read_mesh(bytes, path); });
  lapmesh::Mesh cleaned;
  lapmesh::CleaningStats stats;
  const double clean_s =
      best_seconds(repeats, [&] { cleaned = lapmesh::clean_mesh(raw, &stats, {}); });
  lapmesh::MeshReport report;
  const double report_s =
      best_seconds(repeats, [&] { report = lapmesh::mesh_report(cleaned, stats); });
  const double mb = static_cast<double>(bytes.size()) / 1e6;
  std::printf(
      "{\"mesh\": \"%s\", \"megabytes\": %.1f, \"vertices\": %d, \"faces\": %d, "
      "\"file_s\": %.4f, \"parse_s\": %.4f, \"parse_mb_per_s\": %.0f, \"clean_s\": %.4f, "
      "\"report_s\": %.4f, \"total_s\": %.4f, \"repeats\": %d, \"load_before\": %.2f, "
      "\"load_after\": %.2f}\n",
      path.c_str(), mb, raw.vertex_count(), raw.face_count(), file_s, parse_s, mb / parse_s,
      clean_s, report_s, file_s + parse_s + clean_s + report_s, repeats, load_before,
      load_average());
  return 0;
}
