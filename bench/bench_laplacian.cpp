// Assembly of the Laplacians and mass matrices on the test meshes (tests/data/meshes), a
// 1.3M-face icosphere and stanford-bunny midpoint-subdivided twice (1.1M faces, made here: the
// robust Laplacian's target size).
#include <benchmark/benchmark.h>

#include <map>

#include "bench_data.h"
#include "lapmesh/clean.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/primitives.h"
#include "lapmesh/robust_laplacian.h"
#include "lapmesh/tuning.h"

namespace {

const lapmesh::Mesh& mesh_named(const std::string& name) {
  static std::map<std::string, lapmesh::Mesh> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    auto read = [](const std::string& file) {
      return lapmesh::clean_mesh(
          lapmesh::read_mesh_file(lapmesh::bench::test_data_dir() + "/meshes/" + file + ".obj"));
    };
    lapmesh::Mesh mesh;
    if (name == "icosphere8")
      mesh = lapmesh::icosphere(8);
    else if (name == "stanford-bunny-x16")
      mesh = lapmesh::subdivide_midpoint(lapmesh::subdivide_midpoint(read("stanford-bunny")));
    else
      mesh = read(name);
    it = cache.emplace(name, std::move(mesh)).first;
  }
  return it->second;
}

void label(benchmark::State& state, const lapmesh::Mesh& mesh) {
  state.counters["vertices"] = mesh.vertex_count();
  state.counters["faces"] = mesh.face_count();
}

void BM_CotanLaplacian(benchmark::State& state, std::string name) {
  const lapmesh::Mesh& mesh = mesh_named(name);
  for (auto _ : state)
    benchmark::DoNotOptimize(lapmesh::cotan_laplacian(mesh.positions, mesh.triangles));
  label(state, mesh);
}

void BM_GraphLaplacian(benchmark::State& state, std::string name) {
  const lapmesh::Mesh& mesh = mesh_named(name);
  for (auto _ : state)
    benchmark::DoNotOptimize(lapmesh::graph_laplacian(mesh.triangles, mesh.vertex_count()));
  label(state, mesh);
}

void BM_VoronoiMass(benchmark::State& state, std::string name) {
  const lapmesh::Mesh& mesh = mesh_named(name);
  for (auto _ : state)
    benchmark::DoNotOptimize(
        lapmesh::mass_matrix(lapmesh::MassKind::voronoi, mesh.positions, mesh.triangles));
  label(state, mesh);
}

// L and M of the intrinsic Delaunay triangulation of the tufted cover; "flips" is its flips.
void BM_RobustLaplacian(benchmark::State& state, std::string name) {
  const lapmesh::Mesh& mesh = mesh_named(name);
  int flips = 0;
  for (auto _ : state) {
    lapmesh::RobustLaplacian robust = lapmesh::robust_laplacian(mesh.positions, mesh.triangles);
    flips = robust.flips;
    benchmark::DoNotOptimize(robust);
  }
  label(state, mesh);
  state.counters["flips"] = flips;
}

void register_all() {
  for (const char* name :
       {"spot", "stanford-bunny", "nefertiti", "icosphere8", "stanford-bunny-x16"})
    benchmark::RegisterBenchmark((std::string("robust_laplacian/") + name).c_str(),
                                 BM_RobustLaplacian, name)
        ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("cotan_laplacian/stanford-bunny-x16", BM_CotanLaplacian,
                               "stanford-bunny-x16")
      ->Unit(benchmark::kMillisecond);
  for (const char* name : {"spot", "stanford-bunny", "nefertiti", "icosphere8"}) {
    benchmark::RegisterBenchmark((std::string("cotan_laplacian/") + name).c_str(),
                                 BM_CotanLaplacian, name)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((std::string("graph_laplacian/") + name).c_str(),
                                 BM_GraphLaplacian, name)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((std::string("voronoi_mass/") + name).c_str(), BM_VoronoiMass,
                                 name)
        ->Unit(benchmark::kMillisecond);
  }
}

}  // namespace

int main(int argc, char** argv) {
  lapmesh::tune_process();  // as lapmesh's own main does
  register_all();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}
