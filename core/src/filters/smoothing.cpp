#include "lapmesh/smoothing.h"

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/SparseCore>

#include "lapmesh/error.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/operators.h"
#include "spectrum/sparse_cholesky.h"

namespace lapmesh {
namespace {

constexpr int kMaxIterations = 10000;

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

void check_iterations(const char* what, int iterations) {
  if (iterations < 1 || iterations > kMaxIterations)
    throw ParameterError(std::string(what) + ": iterations must be between 1 and " +
                         std::to_string(kMaxIterations) + ", got " + std::to_string(iterations));
}

void check_lambda(const char* what, double lambda) {
  if (!(lambda > 0.0 && lambda <= 1.0))
    throw ParameterError(std::string(what) + ": lambda must be in (0, 1], got " + number(lambda));
}

// The weights' Laplacian and mass (ones for uniform weights), built together: the robust
// Laplacian's come from one intrinsic triangulation.
LaplaceOperators smoothing_operators(const Mesh& mesh, SmoothingWeights weights, MassKind mass) {
  static constexpr LaplacianKind kKind[] = {LaplacianKind::graph, LaplacianKind::cotan,  // in order
                                            LaplacianKind::robust};
  return laplace_operators(kKind[static_cast<int>(weights)], mass, mesh.positions, mesh.triangles);
}

// D^-1 L in row-major storage, so a step is one pass over the rows. A row with no positive
// weight (all faces degenerate) is left empty: the vertex is fixed.
Eigen::SparseMatrix<double, Eigen::RowMajor> normalized_laplacian(const Mesh& mesh,
                                                                  SmoothingWeights weights) {
  const Eigen::SparseMatrix<double> L =
      smoothing_operators(mesh, weights, MassKind::voronoi).laplacian;
  const Eigen::VectorXd diagonal = L.diagonal();
  const Eigen::VectorXd inverse =
      diagonal.unaryExpr([](double d) { return d > 0.0 ? 1.0 / d : 0.0; });
  return Eigen::SparseMatrix<double, Eigen::RowMajor>(inverse.asDiagonal() * L);
}

// Below this many vertices a step takes well under a millisecond and the threads' start-up and
// barrier cost more than they save (much more on a busy machine, where a barrier waits for a
// descheduled thread).
constexpr Eigen::Index kParallelRows = 100000;

// x <- x - step K x, all three coordinates in one pass over K (Eigen's product makes one pass per
// column).
void explicit_step(const Eigen::SparseMatrix<double, Eigen::RowMajor>& normalized, double step,
                   const Eigen::MatrixX3d& positions, Eigen::MatrixX3d& next) {
  const Eigen::Index n = normalized.rows();
#pragma omp parallel for schedule(static) if (n >= kParallelRows)
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::RowVector3d laplacian_of_position = Eigen::RowVector3d::Zero();
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(normalized, i); it; ++it)
      laplacian_of_position += it.value() * positions.row(it.index());
    next.row(i) = positions.row(i) - step * laplacian_of_position;
  }
}

// Runs the steps, alternating between two buffers.
void check_cancel(const std::atomic<bool>* cancel) {
  if (cancel && *cancel) throw Cancelled();
}

Eigen::MatrixX3d explicit_steps(const Mesh& mesh, SmoothingWeights weights,
                                const std::vector<double>& steps, int iterations,
                                const std::atomic<bool>* cancel) {
  const auto normalized = normalized_laplacian(mesh, weights);
  Eigen::MatrixX3d positions = mesh.positions, next(mesh.positions.rows(), 3);
  for (int i = 0; i < iterations; ++i) {
    check_cancel(cancel);
    for (double step : steps) {
      explicit_step(normalized, step, positions, next);
      positions.swap(next);
    }
  }
  return positions;
}

}  // namespace

SmoothingWeights parse_smoothing_weights(std::string_view name) {
  if (name == "uniform") return SmoothingWeights::uniform;
  if (name == "cotan") return SmoothingWeights::cotan;
  if (name == "robust") return SmoothingWeights::robust;
  throw ParameterError("unknown smoothing weights '" + std::string(name) +
                       "' (expected uniform, cotan or robust)");
}

const char* to_string(SmoothingWeights weights) {
  static constexpr const char* kNames[] = {"uniform", "cotan", "robust"};
  return kNames[static_cast<int>(weights)];
}

Eigen::MatrixX3d explicit_smoothing(const Mesh& mesh, SmoothingWeights weights, double lambda,
                                    int iterations, const std::atomic<bool>* cancel) {
  check_lambda("explicit smoothing", lambda);
  check_iterations("explicit smoothing", iterations);
  return explicit_steps(mesh, weights, {lambda}, iterations, cancel);
}

Eigen::MatrixX3d taubin_smoothing(const Mesh& mesh, SmoothingWeights weights, double lambda,
                                  double mu, int iterations, const std::atomic<bool>* cancel) {
  check_lambda("Taubin smoothing", lambda);
  if (!(mu >= -1.0 && mu < -lambda))
    throw ParameterError(
        "Taubin smoothing: mu must be negative with |mu| > lambda and >= -1 "
        "(-1 <= mu < -" +
        number(lambda) + "), got " + number(mu));
  check_iterations("Taubin smoothing", iterations);
  return explicit_steps(mesh, weights, {lambda, mu}, iterations, cancel);
}

Eigen::MatrixX3d implicit_smoothing(const Mesh& mesh, SmoothingWeights weights, double t,
                                    int iterations, MassKind mass,
                                    const std::atomic<bool>* cancel) {
  if (!(t >= 0.0) || !std::isfinite(t))
    throw ParameterError("implicit smoothing: t must be a finite number >= 0, got " + number(t));
  check_iterations("implicit smoothing", iterations);
  const LaplaceOperators ops = smoothing_operators(mesh, weights, mass);
  // A zero-area vertex (all its faces degenerate; cotan only) has an empty row in L as well;
  // mass 1 keeps M + t L definite and the vertex where it is.
  const Eigen::VectorXd masses =
      ops.mass.unaryExpr([](double area) { return area > 0.0 ? area : 1.0; });
  Eigen::SparseMatrix<double> system = t * ops.laplacian;
  system.diagonal() += masses;

  std::unique_ptr<SparseCholesky> cholesky;
  try {
    cholesky = std::make_unique<SparseCholesky>(system);
  } catch (const NotPositiveDefinite&) {
    throw InputError(
        "implicit smoothing: M + t L could not be factorised (not positive "
        "definite)");
  }
  Eigen::MatrixXd positions = mesh.positions;
  for (int i = 0; i < iterations; ++i) {
    check_cancel(cancel);
    positions = masses.asDiagonal() * positions;
    cholesky->solve_in_place(positions);
  }
  return positions;
}

double default_implicit_time_step(const Mesh& mesh, SmoothingWeights weights) {
  return weights == SmoothingWeights::uniform ? 1.0
                                              : 1e-3 * surface_area(mesh.positions, mesh.triangles);
}

}  // namespace lapmesh
