// The orthogonalisation's tall-skinny products, C = V^T W and W -= V C (V: n x m, W: n x w),
// through OpenBLAS and through lapmesh's own kernels (spectrum/blas.h), each shape's two runs
// next to each other: the measurement behind the own kernels (docs/eigenbasis.md). Shapes: a block
// (m = 8: the orthonormalisation's Gram matrix), the last two blocks (m = 16), the basis
// (m = 64 ... 256) and the locked pairs at k = 1000 against blocks of 4 and 8 columns, on
// 50k and 139k rows (nefertiti's and the subdivided bunny's vertex counts). Real time, on
// OpenMP's default threads; counters: GFlop/s and the GB/s of V read.
//
//   build/bench/bench_narrow_gemm [--benchmark_filter=REGEX]
#include <benchmark/benchmark.h>

#include <random>
#include <string>

#include "lapmesh/tuning.h"
#include "spectrum/blas.h"

namespace {

Eigen::MatrixXd random_matrix(Eigen::Index rows, Eigen::Index cols, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> normal;
  return Eigen::MatrixXd::NullaryExpr(rows, cols, [&]() { return normal(random); });
}

void BM_Narrow(benchmark::State& state, bool transpose, lapmesh::NarrowKernels kernels) {
  const Eigen::Index n = state.range(0), m = state.range(1), w = state.range(2);
  const Eigen::MatrixXd V = random_matrix(n, m, 1);
  Eigen::MatrixXd W = random_matrix(n, w, 2);
  Eigen::MatrixXd C = random_matrix(m, w, 3) * 1e-3;  // W stays finite over the repetitions
  lapmesh::set_narrow_kernels(kernels);
  for (auto _ : state) {
    if (transpose)
      lapmesh::gemm(true, V, W, 1.0, 0.0, C);
    else
      lapmesh::gemm(false, V, C, -1.0, 1.0, W);
    benchmark::ClobberMemory();
  }
  lapmesh::set_narrow_kernels(lapmesh::NarrowKernels::own);
  const double iterations = static_cast<double>(state.iterations());
  state.counters["GFlop/s"] = benchmark::Counter(2e-9 * static_cast<double>(n * m * w) * iterations,
                                                 benchmark::Counter::kIsRate);
  state.counters["GB/s(V)"] = benchmark::Counter(8e-9 * static_cast<double>(n * m) * iterations,
                                                 benchmark::Counter::kIsRate);
}

void register_all() {
  for (const bool transpose : {true, false})
    for (const long n : {49971L, 139122L})
      for (const long m : {8L, 16L, 64L, 128L, 192L, 256L, 1000L})
        for (const long w : {4L, 8L})
          for (const auto& [name, kernels] : {std::pair{"blas", lapmesh::NarrowKernels::blas},
                                              std::pair{"own", lapmesh::NarrowKernels::own}}) {
            const std::string label = std::string(transpose ? "VtW/" : "W-=VC/") + name;
            benchmark::RegisterBenchmark(label.c_str(), BM_Narrow, transpose, kernels)
                ->Args({n, m, w})
                ->ArgNames({"n", "m", "w"})
                ->UseRealTime()
                ->Unit(benchmark::kMillisecond);
          }
}

}  // namespace

int main(int argc, char** argv) {
  lapmesh::tune_process();  // as lapmesh's own main does: OpenBLAS on one thread
  register_all();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}
