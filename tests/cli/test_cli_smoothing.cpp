// The smoothing tests that run the lapmesh binary.
#include <gtest/gtest.h>
#include <Eigen/Dense>
#include <atomic>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include "cli_support.h"
#include "lapmesh/clean.h"
#include "lapmesh/error.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/primitives.h"
#include "lapmesh/smoothing.h"

namespace lapmesh {
namespace {

using test::max_abs;

TEST(FilterCli, SmoothWritesTheSmoothedMeshInTheCleanedOrder) {
  test::TempDir dir;
  const std::string input = test::test_mesh("hand_lowres.obj");
  const Mesh mesh = clean_mesh(read_mesh_file(input));
  auto result =
      test::run_lapmesh("filter " + input + " --type taubin --iterations 4 --lambda 0.4 " +
                        "--mu -0.45 --weights cotan --out " + (dir / "taubin.obj"));
  ASSERT_EQ(result.status, 0) << result.output;
  Mesh written = read_mesh_file(dir / "taubin.obj");
  EXPECT_EQ(written.triangles, mesh.triangles);
  EXPECT_EQ(written.positions, taubin_smoothing(mesh, SmoothingWeights::cotan, 0.4, -0.45, 4));

  result = test::run_lapmesh("filter " + input +
                             " --type laplacian_implicit --iterations 2 --weights cotan " +
                             "--mass barycentric --out " + (dir / "implicit.obj"));
  ASSERT_EQ(result.status, 0) << result.output;
  written = read_mesh_file(dir / "implicit.obj");
  const double t = 1e-3 * surface_area(mesh.positions, mesh.triangles);
  EXPECT_LT(max_abs(written.positions -
                    implicit_smoothing(mesh, SmoothingWeights::cotan, t, 2, MassKind::barycentric)),
            1e-12);

  result =
      test::run_lapmesh("filter " + input + " --type laplacian_explicit --iterations 3 --out " +
                        (dir / "explicit.obj"));
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_EQ(read_mesh_file(dir / "explicit.obj").positions,
            explicit_smoothing(mesh, SmoothingWeights::uniform, 0.5, 3));

  // The defaults are the HTTP API's: 10 iterations, uniform weights, lambda 0.5.
  result = test::run_lapmesh("filter " + input + " --type laplacian_explicit --out " +
                             (dir / "default.obj"));
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_EQ(read_mesh_file(dir / "default.obj").positions,
            explicit_smoothing(mesh, SmoothingWeights::uniform, 0.5, 10));
}

TEST(FilterCli, BadSmoothingOptionsExitWithStatus2AndAMessage) {
  test::TempDir dir;
  const std::string mesh = test::test_mesh("hand_lowres.obj") + " --out " + (dir / "out.obj");
  test::expect_cli_errors(
      "filter " + mesh,
      {
          {"--type gaussian --iterations 3",
           "--type must be one of lowpass, bandreject, transfer, heat, laplacian_explicit, "
           "laplacian_implicit, taubin; got 'gaussian'"},
          {"--type laplacian_explicit --iterations 0",
           "--iterations must be between 1 and 10000, got 0"},
          {"--type laplacian_explicit --iterations 2 --lambda 2",
           "--lambda must be in (0, 1], got 2"},
          {"--type laplacian_explicit --iterations 2 --mu -0.6", "unknown option --mu"},
          {"--type laplacian_explicit --mass barycentric", "unknown option --mass"},
          {"--type taubin --iterations 2 --mu 0.3",
           "--mu must be in [-1, -lambda) = [-1, -0.5), got 0.3"},
          {"--type laplacian_implicit --iterations 2 --t -1",
           "--t must be a finite number >= 0, got -1"},
          {"--type laplacian_implicit --iterations 2 --weights fancy",
           "--weights: unknown smoothing weights 'fancy'"},
          {"--iterations 2", "a filter needs --type"},
      });
  EXPECT_FALSE(std::filesystem::exists(dir / "out.obj"));
}

}  // namespace
}  // namespace lapmesh
