// Spectral filters on a cached 100k x 200 basis (the slider path) and classical smoothing on the
// test meshes (tests/data/meshes).
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <random>

#include <Eigen/QR>

#include "bench_data.h"
#include "lapmesh/clean.h"
#include "lapmesh/filters.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/mass.h"
#include "lapmesh/smoothing.h"
#include "lapmesh/tuning.h"

namespace {

constexpr int kVertices = 100000, kBasisSize = 200;

// Filter timings do not depend on which basis it is, only on its shape, so a random basis made
// M-orthonormal stands in for a computed one.
struct CachedBasis {
  lapmesh::Eigenbasis basis;
  Eigen::MatrixX3d positions;
  Eigen::MatrixX3d coefficients;
};

const CachedBasis& cached_basis() {
  static const CachedBasis cached = [] {
    std::mt19937 random(1);
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    CachedBasis c;
    c.basis.mass =
        Eigen::VectorXd::NullaryExpr(kVertices, [&] { return 1e-5 * (1.5 + uniform(random)); });
    c.basis.eigenvalues = Eigen::VectorXd::LinSpaced(kBasisSize, 0.0, 4000.0);
    const Eigen::MatrixXd random_vectors =
        Eigen::MatrixXd::NullaryExpr(kVertices, kBasisSize, [&] { return uniform(random); });
    // Orthonormal columns Q of M^1/2 V give M-orthonormal columns M^-1/2 Q.
    const Eigen::VectorXd root = c.basis.mass.cwiseSqrt();
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(root.asDiagonal() * random_vectors);
    c.basis.vectors = root.cwiseInverse().asDiagonal() *
                      (qr.householderQ() * Eigen::MatrixXd::Identity(kVertices, kBasisSize));
    c.positions = Eigen::MatrixX3d::NullaryExpr(kVertices, 3, [&] { return uniform(random); });
    c.coefficients = lapmesh::spectral_coefficients(c.basis, c.positions);
    return c;
  }();
  return cached;
}

void label_basis(benchmark::State& state) {
  state.counters["vertices"] = kVertices;
  state.counters["k"] = kBasisSize;
}

void BM_SpectralCoefficients(benchmark::State& state) {
  const CachedBasis& c = cached_basis();
  for (auto _ : state)
    benchmark::DoNotOptimize(lapmesh::spectral_coefficients(c.basis, c.positions));
  label_basis(state);
}

void BM_Lowpass(benchmark::State& state) {
  const CachedBasis& c = cached_basis();
  const int keep = static_cast<int>(state.range(0));
  for (auto _ : state)
    benchmark::DoNotOptimize(lapmesh::lowpass_filter(c.basis, c.coefficients, keep));
  label_basis(state);
}

void BM_Bandreject(benchmark::State& state) {
  const CachedBasis& c = cached_basis();
  const Eigen::VectorXd gains = lapmesh::bandreject_gains(kBasisSize, {3, 10, 57});
  for (auto _ : state)
    benchmark::DoNotOptimize(lapmesh::transfer_filter(c.basis, c.positions, c.coefficients, gains));
  label_basis(state);
}

void BM_Heat(benchmark::State& state) {
  const CachedBasis& c = cached_basis();
  for (auto _ : state)
    benchmark::DoNotOptimize(lapmesh::transfer_filter(
        c.basis, c.positions, c.coefficients, lapmesh::heat_gains(c.basis.eigenvalues, 1e-3)));
  label_basis(state);
}

// The same basis held as float32 (basis_precision), read by the filters as it is held, against
// converting it per use: the columns a low-pass reads widened into a float64 copy first.
const lapmesh::Eigenbasis& float32_basis() {
  static const lapmesh::Eigenbasis basis =
      lapmesh::with_precision(cached_basis().basis, lapmesh::BasisPrecision::float32);
  return basis;
}

void BM_LowpassFloat32(benchmark::State& state) {
  const CachedBasis& c = cached_basis();
  const int keep = static_cast<int>(state.range(0));
  for (auto _ : state)
    benchmark::DoNotOptimize(lapmesh::lowpass_filter(float32_basis(), c.coefficients, keep));
  label_basis(state);
}

void BM_LowpassFloat32Converted(benchmark::State& state) {
  const CachedBasis& c = cached_basis();
  const int keep = static_cast<int>(state.range(0));
  for (auto _ : state) {
    lapmesh::Eigenbasis widened;
    widened.eigenvalues = float32_basis().eigenvalues.head(keep);
    widened.mass = float32_basis().mass;
    widened.vectors = float32_basis().vectors_float32.leftCols(keep).cast<double>();
    benchmark::DoNotOptimize(lapmesh::lowpass_filter(widened, c.coefficients.topRows(keep), keep));
  }
  label_basis(state);
}

void BM_HeatFloat32(benchmark::State& state) {
  const CachedBasis& c = cached_basis();
  for (auto _ : state)
    benchmark::DoNotOptimize(
        lapmesh::transfer_filter(float32_basis(), c.positions, c.coefficients,
                                 lapmesh::heat_gains(c.basis.eigenvalues, 1e-3)));
  label_basis(state);
}

const lapmesh::Mesh& mesh_named(const std::string& name) {
  static std::map<std::string, lapmesh::Mesh> cache;
  auto it = cache.find(name);
  if (it == cache.end())
    it = cache
             .emplace(name, lapmesh::clean_mesh(lapmesh::read_mesh_file(
                                lapmesh::bench::test_data_dir() + "/meshes/" + name + ".obj")))
             .first;
  return it->second;
}

enum class Smoother { explicit_uniform, explicit_cotan, taubin, implicit_cotan };

void BM_Smoothing(benchmark::State& state, std::string name, Smoother smoother) {
  const lapmesh::Mesh& mesh = mesh_named(name);
  const int iterations = static_cast<int>(state.range(0));
  using lapmesh::SmoothingWeights;
  for (auto _ : state) {
    switch (smoother) {
      case Smoother::explicit_uniform:
        benchmark::DoNotOptimize(
            lapmesh::explicit_smoothing(mesh, SmoothingWeights::uniform, 0.5, iterations));
        break;
      case Smoother::explicit_cotan:
        benchmark::DoNotOptimize(
            lapmesh::explicit_smoothing(mesh, SmoothingWeights::cotan, 0.5, iterations));
        break;
      case Smoother::taubin:
        benchmark::DoNotOptimize(
            lapmesh::taubin_smoothing(mesh, SmoothingWeights::uniform, 0.5, -0.53, iterations));
        break;
      case Smoother::implicit_cotan:
        benchmark::DoNotOptimize(lapmesh::implicit_smoothing(
            mesh, SmoothingWeights::cotan,
            1e-3 * lapmesh::surface_area(mesh.positions, mesh.triangles), iterations));
        break;
    }
  }
  state.counters["vertices"] = mesh.vertex_count();
}

// Wall time is what a slider feels; the process CPU time (both threads) is the work, which is
// what to read on a busy machine.
void register_all() {
  // The coefficients are computed once per (basis, positions): the price of the first request.
  for (auto* b :
       {benchmark::RegisterBenchmark("spectral_coefficients/100k x 200", BM_SpectralCoefficients),
        benchmark::RegisterBenchmark("lowpass/100k x 200", BM_Lowpass)->Arg(50)->Arg(200),
        benchmark::RegisterBenchmark("bandreject_3/100k x 200", BM_Bandreject),
        benchmark::RegisterBenchmark("heat/100k x 200", BM_Heat),
        benchmark::RegisterBenchmark("lowpass_float32/100k x 200", BM_LowpassFloat32)
            ->Arg(50)
            ->Arg(200),
        benchmark::RegisterBenchmark("lowpass_float32_converted/100k x 200",
                                     BM_LowpassFloat32Converted)
            ->Arg(50)
            ->Arg(200),
        benchmark::RegisterBenchmark("heat_float32/100k x 200", BM_HeatFloat32)})
    b->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
  const std::pair<const char*, Smoother> smoothers[] = {
      {"explicit_uniform", Smoother::explicit_uniform},
      {"explicit_cotan", Smoother::explicit_cotan},
      {"taubin", Smoother::taubin},
      {"implicit_cotan", Smoother::implicit_cotan}};
  for (const char* name : {"spot", "nefertiti"})
    for (const auto& [label, smoother] : smoothers)
      benchmark::RegisterBenchmark((label + std::string("/") + name).c_str(), BM_Smoothing, name,
                                   smoother)
          ->Arg(1)
          ->Arg(10)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime()
          ->MeasureProcessCPUTime();
}

}  // namespace

int main(int argc, char** argv) {
  lapmesh::tune_process();  // as lapmesh's own main does
  register_all();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
