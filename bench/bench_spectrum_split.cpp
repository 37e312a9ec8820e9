// Where the block eigensolver's time goes: one compute_eigenbasis run (cotan L, Voronoi M,
// the default method) on a mesh, printed as one JSON line: the split of the iterations
// (SpectrumTimings: solves, orthogonalisation, Rayleigh-Ritz, locking, restarts, and the rest:
// the final checks and the unscaling), the peak memory, the process's CPU time (user + system,
// all threads; nearer a quiet run's time than the wall time on a shared machine) and the load
// average before and after.
//
//   build/bench/bench_spectrum_split MESH.obj K [SUBDIVISIONS]
// SUBDIVISIONS midpoint-subdivides the mesh that many times first (stanford-bunny once:
// 139,339 vertices), so that no large mesh is stored.
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "lapmesh/clean.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/primitives.h"
#include "lapmesh/spectrum.h"
#include "lapmesh/tuning.h"

namespace {

double load_average() {
  std::ifstream in("/proc/loadavg");
  double load = -1;
  in >> load;
  return load;
}

}  // namespace

int main(int argc, char** argv) {
  lapmesh::tune_process();  // as the CLI does: see lapmesh/tuning.h
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s MESH.obj K [SUBDIVISIONS]\n", argv[0]);
    return 2;
  }
  lapmesh::Mesh mesh = lapmesh::clean_mesh(lapmesh::read_mesh_file(argv[1]));
  for (int i = 0, times = argc > 3 ? std::atoi(argv[3]) : 0; i < times; ++i)
    mesh = lapmesh::subdivide_midpoint(mesh);
  lapmesh::SpectrumOptions options;
  options.k = std::atoi(argv[2]);
  const double load_before = load_average();
  lapmesh::SpectrumTimings t;
  const lapmesh::Eigenbasis basis = lapmesh::compute_eigenbasis(
      mesh, lapmesh::LaplacianKind::cotan, lapmesh::MassKind::voronoi, options, &t);
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double rest = t.iteration_seconds - t.solve_seconds - t.orthogonalization_seconds -
                      t.ritz_seconds - t.lock_seconds - t.restart_seconds;
  std::printf(
      "{\"vertices\": %d, \"k\": %d, \"pairs\": %d, \"assembly\": %.3f, \"factorization\": %.3f, "
      "\"iterations\": %.3f, \"solves\": %.3f, \"orthogonalization\": %.3f, \"ritz\": %.3f, "
      "\"locking\": %.3f, \"restarts\": %.3f, \"rest\": %.3f, \"vectors_solved\": %lld, "
      "\"cycles\": %d, \"peak_memory_mb\": %.0f, "
      "\"cpu\": %.3f, \"load_before\": %.2f, \"load_after\": %.2f}\n",
      mesh.vertex_count(), options.k, basis.size(), t.assembly_seconds, t.factorization_seconds,
      t.iteration_seconds, t.solve_seconds, t.orthogonalization_seconds, t.ritz_seconds,
      t.lock_seconds, t.restart_seconds, rest, t.vectors_solved, t.cycles,
      static_cast<double>(usage.ru_maxrss) / 1024.0,
      static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
          1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec),
      load_before, load_average());
  return 0;
}
