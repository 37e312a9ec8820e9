// Surface editing: the cost of one handle move with the session's factorisation cached, the
// one-off factorisation, and (for comparison) a fresh factorisation per move.
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>

#include "bench_data.h"
#include "lapmesh/arap.h"
#include "lapmesh/clean.h"
#include "lapmesh/editing.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/primitives.h"
#include "lapmesh/tuning.h"

namespace lapmesh {
namespace {

Mesh load(const std::string& name) {
  return clean_mesh(read_mesh_file(lapmesh::bench::test_data_dir() + "/meshes/" + name));
}

// The geodesic disc around vertex 0 holding about `size` vertices (radius by bisection).
struct EditCase {
  Mesh mesh;
  EditRegion region;
  Eigen::RowVector3d handle_rest;
  double step;  // handle displacement per move
};

EditCase make_case(Mesh mesh, int size) {
  EditCase c;
  c.mesh = std::move(mesh);
  const double diagonal =
      (c.mesh.positions.colwise().maxCoeff() - c.mesh.positions.colwise().minCoeff()).norm();
  double low = 0, high = 2 * diagonal;
  for (int i = 0; i < 30; ++i) {
    const double mid = 0.5 * (low + high);
    (static_cast<int>(vertices_within_distance(c.mesh, 0, mid).size()) < size ? low : high) = mid;
  }
  c.region.roi = vertices_within_distance(c.mesh, 0, high);
  c.region.handles = {0};
  c.handle_rest = c.mesh.positions.row(0);
  c.step = 0.01 * diagonal;
  return c;
}

const EditCase& linear_case() {  // nefertiti subdivided once: ~200k vertices, ROI 100k
  static const EditCase c = make_case(subdivide_midpoint(load("nefertiti.obj")), 100000);
  return c;
}

const EditCase& arap_case() {  // stanford-bunny: 34,834 vertices, ROI 30k
  static const EditCase c = make_case(load("stanford-bunny.obj"), 30000);
  return c;
}

// The handle goes round a small circle, one step per move.
Eigen::MatrixX3d target(const EditCase& c, int move) {
  const double angle = 0.3 * move;
  return c.handle_rest + c.step * Eigen::RowVector3d(std::cos(angle), std::sin(angle), 1.0);
}

void label(benchmark::State& state, const EditCase& c) {
  state.SetLabel(std::to_string(c.mesh.vertex_count()) + " vertices, ROI " +
                 std::to_string(c.region.roi.size()));
}

void BM_LinearFactorise(benchmark::State& state) {
  const EditCase& c = linear_case();
  for (auto _ : state)
    benchmark::DoNotOptimize(LaplacianEditor(c.mesh, LaplacianKind::cotan, c.region));
  label(state, c);
}

void BM_LinearMoveCached(benchmark::State& state) {
  const EditCase& c = linear_case();
  const LaplacianEditor editor(c.mesh, LaplacianKind::cotan, c.region);
  int move = 0;
  for (auto _ : state) benchmark::DoNotOptimize(editor.solve(target(c, ++move)));
  label(state, c);
}

void BM_LinearMoveRefactorised(benchmark::State& state) {
  const EditCase& c = linear_case();
  int move = 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(
        LaplacianEditor(c.mesh, LaplacianKind::cotan, c.region).solve(target(c, ++move)));
  label(state, c);
}

void BM_ArapFactorise(benchmark::State& state) {
  const EditCase& c = arap_case();
  for (auto _ : state) benchmark::DoNotOptimize(ArapEditor(c.mesh, c.region));
  label(state, c);
}

// A drag frame as the server runs one for a named `drag`: the cached factorisation, the drag's
// warm start (the previous frame's rotations and positions), state.range(0) iterations at most
// with the default tolerance and Anderson acceleration; state.range(1) threads (the default 1;
// 0 = OpenMP's default, OMP_NUM_THREADS).
void BM_ArapDragFrame(benchmark::State& state) {
  const EditCase& c = arap_case();
  const ArapEditor editor(c.mesh, c.region);
  ArapWarmStart drag;
  ArapOptions options;
  options.max_iterations = static_cast<int>(state.range(0));
  options.threads = static_cast<int>(state.range(1));
  int move = 0;
  int iterations = 0;
  for (auto _ : state) {
    const ArapResult result = editor.solve(target(c, ++move), options, &drag);
    iterations += result.iterations;
    benchmark::DoNotOptimize(result.positions.data());
  }
  state.counters["iterations"] = benchmark::Counter(iterations, benchmark::Counter::kAvgIterations);
  label(state, c);
}

// Two drags at once, as a server runs two clients' frames: each thread its own session (the
// factorisation is outside the timing) and warm start, 5 iterations a frame.
void BM_ArapDragFrameConcurrent(benchmark::State& state) {
  const EditCase& c = arap_case();
  const ArapEditor editor(c.mesh, c.region);
  ArapWarmStart drag;
  ArapOptions options;
  options.max_iterations = 5;
  int move = 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(editor.solve(target(c, ++move), options, &drag).positions.data());
  label(state, c);
}

// A one-shot edit from the rest state with the default options (converging, at most 100).
void BM_ArapOneShot(benchmark::State& state) {
  const EditCase& c = arap_case();
  const ArapEditor editor(c.mesh, c.region);
  int move = 0;
  int iterations = 0;
  for (auto _ : state) {
    const ArapResult result = editor.solve(target(c, ++move), ArapOptions{}, nullptr);
    iterations += result.iterations;
    benchmark::DoNotOptimize(result.positions.data());
  }
  state.counters["iterations"] = benchmark::Counter(iterations, benchmark::Counter::kAvgIterations);
  label(state, c);
}

BENCHMARK(BM_LinearFactorise)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_LinearMoveCached)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LinearMoveRefactorised)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_ArapFactorise)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ArapDragFrame)
    ->Unit(benchmark::kMillisecond)
    ->ArgNames({"iterations", "threads"})
    ->ArgsProduct({{3, 5, 10}, {1, 0}});
BENCHMARK(BM_ArapDragFrameConcurrent)->Unit(benchmark::kMillisecond)->Threads(2)->UseRealTime();
BENCHMARK(BM_ArapOneShot)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace lapmesh

int main(int argc, char** argv) {
  lapmesh::tune_process();  // as lapmesh's own main does
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}
