// Welding on read (clean.h) against reading itself: read_mesh of OBJ and GLB bytes held in
// memory, then weld_targets (exact, and a 1e-6 tolerance) on what was read, for a scan and a
// 1.3M-face icosphere, each also split (every triangle its own three vertices, as a flat-shaded
// export). docs/performance.md has the figures.
#include <benchmark/benchmark.h>

#include <map>
#include <string>

#include "bench_data.h"
#include "lapmesh/clean.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/primitives.h"
#include "lapmesh/tuning.h"

namespace {

using lapmesh::Mesh;
using lapmesh::MeshFormat;

Mesh source(const std::string& name) {
  const bool split_it = name.ends_with("_split");
  const std::string base = split_it ? name.substr(0, name.size() - 6) : name;
  Mesh mesh = base == "icosphere8"
                  ? lapmesh::icosphere(8)
                  : lapmesh::clean_mesh(lapmesh::read_mesh_file(lapmesh::bench::test_data_dir() +
                                                                "/meshes/" + base + ".obj"));
  return split_it ? split_corners(mesh) : mesh;
}

const std::string& file_bytes(const std::string& name, MeshFormat format) {
  static std::map<std::pair<std::string, MeshFormat>, std::string> cache;
  auto it = cache.find({name, format});
  if (it == cache.end())
    it = cache.emplace(std::pair{name, format}, lapmesh::write_mesh(source(name), format)).first;
  return it->second;
}

void BM_Read(benchmark::State& state, std::string name, MeshFormat format) {
  const std::string& bytes = file_bytes(name, format);
  for (auto _ : state) benchmark::DoNotOptimize(lapmesh::read_mesh(bytes));
  state.counters["vertices"] = static_cast<double>(lapmesh::read_mesh(bytes).vertex_count());
}

void BM_Weld(benchmark::State& state, std::string name, MeshFormat format, double tolerance) {
  const Mesh raw = lapmesh::read_mesh(file_bytes(name, format));
  const lapmesh::WeldOptions weld{
      tolerance > 0 ? lapmesh::WeldOptions::Mode::tolerance : lapmesh::WeldOptions::Mode::exact,
      tolerance};
  for (auto _ : state) benchmark::DoNotOptimize(lapmesh::weld_targets(raw, weld));
  state.counters["vertices"] = raw.vertex_count();
}

void register_mesh(const std::string& name) {
  for (const auto& [format, label] :
       {std::pair{MeshFormat::obj, "obj"}, std::pair{MeshFormat::glb, "glb"}}) {
    benchmark::RegisterBenchmark(("read/" + name + "/" + label).c_str(), BM_Read, name, format)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("weld_exact/" + name + "/" + label).c_str(), BM_Weld, name,
                                 format, 0.0)
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::RegisterBenchmark(("weld_1e-6/" + name + "/obj").c_str(), BM_Weld, name,
                               MeshFormat::obj, 1e-6)
      ->Unit(benchmark::kMillisecond);
}

}  // namespace

int main(int argc, char** argv) {
  lapmesh::tune_process();
  for (const char* name : {"nefertiti", "nefertiti_split", "icosphere8", "icosphere8_split"})
    register_mesh(name);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
