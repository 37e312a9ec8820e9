// CPU and wall time of the eigensolver's factorisation of L - sigma M (cotan L, Voronoi M, the
// shift compute_eigenbasis uses) and of its block solves, for one fill-reducing ordering: the
// measurement behind the ordering's choice (docs/eigenbasis.md). CPU time is user + system of
// all threads, what stays comparable on a shared machine.
//
//   build/bench/bench_cholesky_solve MESH.obj SUBDIVISIONS BLOCK SOLVES [auto|amd|metis|split]
// SUBDIVISIONS midpoint subdivisions first; SOLVES solves of BLOCK random columns each.
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "lapmesh/clean.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/operators.h"
#include "lapmesh/primitives.h"
#include "lapmesh/tuning.h"
#include "spectrum/sparse_cholesky.h"

namespace {
double cpu() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}
double peak_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}
double wall() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

int main(int argc, char** argv) {
  lapmesh::tune_process();
  if (argc < 5) {
    std::fprintf(stderr, "usage: %s MESH.obj SUBDIVISIONS BLOCK SOLVES [auto|amd|metis|split]\n",
                 argv[0]);
    return 2;
  }
  const std::string mode = argc > 5 ? argv[5] : "auto";
  const auto ordering = mode == "metis"   ? lapmesh::CholeskyOrdering::nested_dissection
                        : mode == "split" ? lapmesh::CholeskyOrdering::split_nested_dissection
                        : mode == "amd"   ? lapmesh::CholeskyOrdering::minimum_degree
                                          : lapmesh::CholeskyOrdering::automatic;
  lapmesh::Mesh mesh = lapmesh::clean_mesh(lapmesh::read_mesh_file(argv[1]));
  for (int i = 0; i < std::atoi(argv[2]); ++i) mesh = lapmesh::subdivide_midpoint(mesh);
  const int block = std::atoi(argv[3]), solves = std::atoi(argv[4]);
  const auto ops = lapmesh::laplace_operators(
      lapmesh::LaplacianKind::cotan, lapmesh::MassKind::voronoi, mesh.positions, mesh.triangles);
  const double sigma = -2 * M_PI / ops.mass.sum();
  Eigen::SparseMatrix<double> shifted = ops.laplacian;
  for (Eigen::Index i = 0; i < shifted.rows(); ++i) shifted.coeffRef(i, i) -= sigma * ops.mass[i];
  shifted.makeCompressed();
  double c0 = cpu(), w0 = wall();
  lapmesh::SparseCholesky chol(shifted, lapmesh::CholeskySolves::parallel_columns, ordering);
  double c1 = cpu(), w1 = wall();
  Eigen::MatrixXd B = Eigen::MatrixXd::Random(shifted.rows(), block);
  Eigen::MatrixXd once = B;  // one solve of the start block: its bytes identify the factor
  chol.solve_in_place(once);
  std::uint64_t hash = 14695981039346656037ull;  // FNV-1a 64
  const auto* bytes = reinterpret_cast<const unsigned char*>(once.data());
  for (std::size_t i = 0; i < sizeof(double) * static_cast<std::size_t>(once.size()); ++i)
    hash = (hash ^ bytes[i]) * 1099511628211ull;
  const double c1s = cpu(), w1s = wall();
  for (int s = 0; s < solves; ++s) {
    chol.solve_in_place(B);
    B.colwise().normalize();
  }
  double c2 = cpu(), w2 = wall();
  const lapmesh::CholeskyStats& st = chol.stats();
  std::printf(
      "{\"vertices\": %ld, \"ordering\": \"%s\", \"factor_bytes\": %zu, \"factor_cpu\": %.3f, "
      "\"factor_wall\": %.3f, \"block\": %d, \"solves\": %d, \"solve_cpu_ms\": %.2f, "
      "\"solve_wall_ms\": %.2f, \"ordering_used\": \"%s\", \"factor_nonzeros\": %.0f, "
      "\"flops\": %.4g, \"analysis_cpu\": %.3f, \"analysis_wall\": %.3f, \"ordering_wall\": %.3f, "
      "\"numeric_cpu\": %.3f, \"numeric_wall\": %.3f, \"peak_mb\": %.0f, \"solution_fnv\": "
      "\"%016llx\"}\n",
      static_cast<long>(shifted.rows()), mode.c_str(), chol.memory_bytes(), c1 - c0, w1 - w0, block,
      solves, 1e3 * (c2 - c1s) / solves, 1e3 * (w2 - w1s) / solves,
      st.ordering == lapmesh::CholeskyOrdering::nested_dissection         ? "metis"
      : st.ordering == lapmesh::CholeskyOrdering::split_nested_dissection ? "split"
                                                                          : "amd",
      st.factor_nonzeros, st.flops, st.analysis_cpu_seconds, st.analysis_seconds,
      st.ordering_seconds, st.factorization_cpu_seconds, st.factorization_seconds, peak_mb(),
      static_cast<unsigned long long>(hash));
}
