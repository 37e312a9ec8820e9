// Assembly of the Laplacians and mass matrices on the test meshes (tests/data/meshes) and
// a 1.3M-face icosphere.
#include <benchmark/benchmark.h>

#include <map>

#include "lapmesh/clean.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/primitives.h"
#include "lapmesh/tuning.h"

namespace {

const lapmesh::Mesh& mesh_named(const std::string& name) {
  static std::map<std::string, lapmesh::Mesh> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    lapmesh::Mesh mesh =
        name == "icosphere8"
            ? lapmesh::icosphere(8)
            : lapmesh::clean_mesh(lapmesh::read_mesh_file(std::string(LAPMESH_TEST_DATA_DIR) +
                                                          "/meshes/" + name + ".obj"));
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

void register_all() {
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
