#include <atomic>
#include <cmath>
#include <limits>
#include <random>
#include <set>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include <atomic>

#include "lapmesh/clean.h"
#include "lapmesh/error.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/primitives.h"
#include "lapmesh/smoothing.h"
#include "support.h"

namespace lapmesh {
namespace {

using test::max_abs;

Mesh bumpy_sphere() { return test::bumpy_sphere(11); }

// Volume enclosed by a closed, consistently oriented mesh (divergence theorem).
double enclosed_volume(const Eigen::MatrixX3d& positions, const Eigen::MatrixX3i& triangles) {
  double volume = 0.0;
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const Eigen::Vector3d a = positions.row(triangles(f, 0)), b = positions.row(triangles(f, 1)),
                          c = positions.row(triangles(f, 2));
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume;
}

// A flat grid with noise in z only: what smoothing is for.
Mesh noisy_plane() {
  Mesh mesh = planar_grid(16, 16, 0.2);
  std::mt19937 random(5);
  std::uniform_real_distribution<double> noise(-0.02, 0.02);
  for (int v = 0; v < mesh.vertex_count(); ++v) mesh.positions(v, 2) = noise(random);
  return mesh;
}

// Sum over vertices of (L z)_i^2 / m_i for the height z: the squared curvature of the height
// field integrated over the surface, which weights frequency i by lambda_i^2 and so measures
// noise.
double bending_energy(const Mesh& mesh, const Eigen::MatrixX3d& x) {
  const Eigen::VectorXd Lz = cotan_laplacian(mesh.positions, mesh.triangles) * x.col(2);
  const Eigen::VectorXd m = vertex_areas(MassKind::voronoi, mesh.positions, mesh.triangles);
  return Lz.cwiseAbs2().cwiseQuotient(m).sum();
}

TEST(Smoothing, ExplicitUniformStepMovesTowardTheNeighbourMean) {
  const Mesh mesh = bumpy_sphere();
  const double lambda = 0.3;
  const Eigen::MatrixX3d smoothed = explicit_smoothing(mesh, SmoothingWeights::uniform, lambda, 1);
  std::vector<std::set<int>> neighbours(mesh.vertex_count());
  for (int f = 0; f < mesh.face_count(); ++f)
    for (int k = 0; k < 3; ++k) {
      neighbours[mesh.triangles(f, k)].insert(mesh.triangles(f, (k + 1) % 3));
      neighbours[mesh.triangles(f, (k + 1) % 3)].insert(mesh.triangles(f, k));
    }
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
    for (int u : neighbours[v]) mean += mesh.positions.row(u);
    mean /= static_cast<double>(neighbours[v].size());
    const Eigen::RowVector3d expected =
        mesh.positions.row(v) + lambda * (mean - mesh.positions.row(v));
    EXPECT_LT((smoothed.row(v) - expected).norm(), 1e-14) << v;
  }
}

TEST(Smoothing, EverySmootherLowersTheBendingEnergy) {
  const Mesh mesh = noisy_plane();
  const double before = bending_energy(mesh, mesh.positions);
  for (SmoothingWeights weights : {SmoothingWeights::uniform, SmoothingWeights::cotan}) {
    const double t = weights == SmoothingWeights::uniform ? 1.0 : 0.002;
    const double after[] = {bending_energy(mesh, explicit_smoothing(mesh, weights, 0.5, 3)),
                            bending_energy(mesh, taubin_smoothing(mesh, weights, 0.5, -0.53, 3)),
                            bending_energy(mesh, implicit_smoothing(mesh, weights, t, 1))};
    for (double energy : after) EXPECT_LT(energy, 0.2 * before) << to_string(weights);
  }
}

// Against a dense solve of (M + t L) x' = M x, twice.
TEST(Smoothing, ImplicitMatchesADenseSolve) {
  const Mesh mesh = bumpy_sphere();
  const double t = 0.02;
  const Eigen::VectorXd m = vertex_areas(MassKind::barycentric, mesh.positions, mesh.triangles);
  const Eigen::MatrixXd system =
      Eigen::MatrixXd(m.asDiagonal()) +
      t * Eigen::MatrixXd(cotan_laplacian(mesh.positions, mesh.triangles));
  const Eigen::LDLT<Eigen::MatrixXd> dense(system);
  const Eigen::MatrixX3d once = dense.solve(m.asDiagonal() * mesh.positions);
  const Eigen::MatrixX3d twice = dense.solve(m.asDiagonal() * once);
  const Eigen::MatrixX3d smoothed =
      implicit_smoothing(mesh, SmoothingWeights::cotan, t, 2, MassKind::barycentric);
  EXPECT_LT(max_abs(smoothed - twice), 1e-12);
  EXPECT_GT(max_abs(smoothed - mesh.positions), 1e-2);
}

TEST(Smoothing, ARaisedCancelFlagStopsEverySmoother) {
  const Mesh mesh = bumpy_sphere();
  std::atomic<bool> cancel{true};
  const auto w = SmoothingWeights::uniform;
  EXPECT_THROW(explicit_smoothing(mesh, w, 0.5, 3, &cancel), Cancelled);
  EXPECT_THROW(taubin_smoothing(mesh, w, 0.5, -0.53, 3, &cancel), Cancelled);
  EXPECT_THROW(implicit_smoothing(mesh, w, 1.0, 3, MassKind::voronoi, &cancel), Cancelled);
  cancel = false;
  EXPECT_EQ(explicit_smoothing(mesh, w, 0.5, 3, &cancel), explicit_smoothing(mesh, w, 0.5, 3));
}

TEST(Smoothing, ImplicitWithVanishingTIsTheIdentity) {
  const Mesh mesh = bumpy_sphere();
  for (SmoothingWeights weights : {SmoothingWeights::uniform, SmoothingWeights::cotan}) {
    EXPECT_LT(max_abs(implicit_smoothing(mesh, weights, 0.0, 3) - mesh.positions), 1e-14);
    EXPECT_LT(max_abs(implicit_smoothing(mesh, weights, 1e-10, 3) - mesh.positions), 1e-8);
    EXPECT_GT(max_abs(implicit_smoothing(mesh, weights, 1e-3, 3) - mesh.positions), 1e-6);
  }
}

// The reason Taubin smoothing exists: at equal iterations it keeps the volume that explicit
// Laplacian smoothing shrinks away.
TEST(Smoothing, TaubinShrinksSpotFarLessThanExplicit) {
  const Mesh spot = clean_mesh(read_mesh_file(test::test_mesh("spot.obj")));
  const double volume = enclosed_volume(spot.positions, spot.triangles);
  ASSERT_GT(volume, 0.0);
  const int iterations = 50;
  const double explicit_ratio =
      enclosed_volume(explicit_smoothing(spot, SmoothingWeights::uniform, 0.5, iterations),
                      spot.triangles) /
      volume;
  const double taubin_ratio =
      enclosed_volume(taubin_smoothing(spot, SmoothingWeights::uniform, 0.5, -0.53, iterations),
                      spot.triangles) /
      volume;
  std::printf("volume kept after %d iterations: explicit %.4f, Taubin %.4f\n", iterations,
              explicit_ratio, taubin_ratio);
  // Measured: explicit 0.895, Taubin 1.007.
  EXPECT_NEAR(explicit_ratio, 0.895, 0.005);
  EXPECT_NEAR(taubin_ratio, 1.0, 0.01);
}

TEST(Smoothing, BadParametersAreClearErrors) {
  const Mesh mesh = bumpy_sphere();
  const auto uniform = SmoothingWeights::uniform;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(test::parameter_error_of([&] { explicit_smoothing(mesh, uniform, 0.0, 1); }),
            "explicit smoothing: lambda must be in (0, 1], got 0");
  EXPECT_EQ(test::parameter_error_of([&] { explicit_smoothing(mesh, uniform, 1.5, 1); }),
            "explicit smoothing: lambda must be in (0, 1], got 1.5");
  EXPECT_NE(
      test::parameter_error_of([&] { explicit_smoothing(mesh, uniform, nan, 1); }).find("got nan"),
      std::string::npos);
  EXPECT_EQ(test::parameter_error_of([&] { explicit_smoothing(mesh, uniform, 0.5, 0); }),
            "explicit smoothing: iterations must be between 1 and 10000, got 0");
  EXPECT_EQ(test::parameter_error_of([&] {
              taubin_smoothing(mesh, uniform, 0.5, 10001, 1);
            }).substr(0, 28),
            "Taubin smoothing: mu must be");
  EXPECT_EQ(test::parameter_error_of([&] { taubin_smoothing(mesh, uniform, 0.5, -0.4, 1); }),
            "Taubin smoothing: mu must be negative with |mu| > lambda and >= -1 "
            "(-1 <= mu < -0.5), got -0.4");
  EXPECT_EQ(test::parameter_error_of([&] { taubin_smoothing(mesh, uniform, 0.5, -0.53, 10001); }),
            "Taubin smoothing: iterations must be between 1 and 10000, got 10001");
  EXPECT_EQ(test::parameter_error_of([&] { implicit_smoothing(mesh, uniform, -1.0, 1); }),
            "implicit smoothing: t must be a finite number >= 0, got -1");
  EXPECT_NE(test::parameter_error_of([&] {
              implicit_smoothing(mesh, uniform, INFINITY, 1);
            }).find("got inf"),
            std::string::npos);
  EXPECT_EQ(test::parameter_error_of([] { parse_smoothing_weights("fancy"); }),
            "unknown smoothing weights 'fancy' (expected uniform, cotan or robust)");
}

}  // namespace
}  // namespace lapmesh
