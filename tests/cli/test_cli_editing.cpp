// The editing tests that run the lapmesh binary.
#include <gtest/gtest.h>
#include <Eigen/Dense>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include "cli_support.h"
#include "lapmesh/arap.h"
#include "lapmesh/clean.h"
#include "lapmesh/editing.h"
#include "lapmesh/error.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/primitives.h"

namespace lapmesh {
namespace {

using test::max_distance;

std::string write_ids(const test::TempDir& dir, const std::string& name,
                      const std::vector<int>& ids) {
  std::ofstream out(dir / name);
  for (int v : ids) out << v << (v % 7 ? ' ' : '\n');
  return dir / name;
}

TEST(EditCli, LaplacianWithRoiFileReproducesTheSharedReference) {
  const nlohmann::json& reference = test::reference_json()["editing.spot_low_resolution"];
  const auto target = reference["target"].get<std::vector<double>>();
  const auto expected = reference["result_positions"].get<std::vector<std::vector<double>>>();
  test::TempDir dir;
  const std::string roi = write_ids(dir, "roi.txt", reference["roi"].get<std::vector<int>>());
  char handle[128];
  std::snprintf(handle, sizeof handle, "%d:%.17g,%.17g,%.17g", reference["handle"].get<int>(),
                target[0], target[1], target[2]);
  const auto result = test::run_lapmesh("edit " + test::test_mesh("spot_low_resolution.obj") +
                                        " --method laplacian --roi @" + roi + " --handle " +
                                        handle + " --out " + (dir / "out.obj"));
  ASSERT_EQ(result.status, 0) << result.output;
  const Mesh out = read_mesh_file(dir / "out.obj");
  ASSERT_EQ(out.vertex_count(), static_cast<int>(expected.size()));
  double deviation = 0;
  for (int v = 0; v < out.vertex_count(); ++v)
    deviation = std::max(
        deviation,
        (out.positions.row(v) - Eigen::RowVector3d(expected[v][0], expected[v][1], expected[v][2]))
            .norm());
  EXPECT_LT(deviation, 1e-9);
}

TEST(EditCli, ArapWithGeodesicRoiAndAnchorsMeetsTheConstraints) {
  const Mesh mesh = test::clean_test_mesh("spot_low_resolution.obj");
  test::TempDir dir;
  const std::vector<int> roi = vertices_within_distance(mesh, 261, 0.5);
  const int anchor = roi[roi.size() / 2] == 261 ? roi[1] : roi[roi.size() / 2];
  const std::string anchors = write_ids(dir, "anchors.txt", {anchor});
  const Eigen::RowVector3d target = mesh.positions.row(261) + Eigen::RowVector3d(0, 0.2, 0);
  char handle[128];
  std::snprintf(handle, sizeof handle, "261:%.17g,%.17g,%.17g", target[0], target[1], target[2]);
  const auto result =
      test::run_lapmesh("edit " + test::test_mesh("spot_low_resolution.obj") +
                        " --method arap --roi-center 261 --roi-radius 0.5 --anchors @" + anchors +
                        " --handle " + handle + " --iterations 5 --out " + (dir / "out.obj"));
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("5 iteration(s)"), std::string::npos) << result.output;
  const Mesh out = read_mesh_file(dir / "out.obj");
  ASSERT_EQ(out.vertex_count(), mesh.vertex_count());
  EXPECT_LT((out.positions.row(261) - target).norm(), 1e-12);
  EXPECT_LT((out.positions.row(anchor) - mesh.positions.row(anchor)).norm(), 1e-12);
  EXPECT_GT(max_distance(out.positions, mesh.positions), 0.1);
}

TEST(EditCli, StretchMovesTheTopByRateTimesExtent) {
  test::TempDir dir;
  const auto result =
      test::run_lapmesh("edit " + test::test_mesh("spot_low_resolution.obj") +
                        " --method stretch --axis y --rate 0.5 --out " + (dir / "out.obj"));
  ASSERT_EQ(result.status, 0) << result.output;
  const Mesh mesh = test::clean_test_mesh("spot_low_resolution.obj");
  const Mesh out = read_mesh_file(dir / "out.obj");
  const double extent = mesh.positions.col(1).maxCoeff() - mesh.positions.col(1).minCoeff();
  EXPECT_NEAR(out.positions.col(1).maxCoeff(), mesh.positions.col(1).maxCoeff() + 0.5 * extent,
              1e-12);
  EXPECT_EQ(out.positions.col(1).minCoeff(), mesh.positions.col(1).minCoeff());
}

TEST(EditCli, BadInputExitsWithStatus2AndAMessage) {
  test::TempDir dir;
  const std::string mesh = test::test_mesh("spot_low_resolution.obj") + " ";
  const std::string out = " --out " + (dir / "out.obj");
  const std::string roi = write_ids(dir, "roi.txt", {1, 2, 3});
  { std::ofstream(dir / "bad.txt") << "1 2 x3\n"; }
  const std::string ids = " --roi @" + roi;
  const std::pair<std::string, std::string> cases[] = {
      {ids + " --handle 500:0,0,0", "handle vertex 500 is outside the ROI"},
      {ids + " --handle 1:0,nan,0", "--handle Y: expected a finite number, got 'nan'"},
      {ids + " --handle 1:0,0", "--handle: expected V:X,Y,Z or V:X,Y,Z:R, got '1:0,0'"},
      {"--roi @" + (dir / "bad.txt") + " --handle 1:0,0,0", "--roi: expected an integer, got 'x3'"},
      {"--roi @" + (dir / "missing.txt") + " --handle 1:0,0,0", "cannot open"},
      {"--roi 1,2,9999 --handle 1:0,0,0",
       "--roi: vertex 9999 does not exist (the mesh has 829 vertices)"},
      {"--roi-center 5000 --roi-radius 0.1 --handle 1:0,0,0",
       "--roi-center must be a vertex id in [0, 829), got 5000"},
      {"--roi-center 1 --handle 1:0,0,0", "an ROI needs --roi-center and --roi-radius"},
      {"--roi 1,2 --roi-center 1 --roi-radius 0.1 --handle 1:0,0,0",
       "give --roi or --roi-center with --roi-radius, not both"},
      {"--roi-center 1 --roi-radius 0.1 --handle 1:0,0,0 --anchors @" + roi,
       "is both a handle and an anchor"},
      {ids, "a laplacian edit needs at least one handle: --handle V:X,Y,Z"},
      {"--handle 1:0,0,0", "a laplacian edit needs --roi"},
      {"--method arap --laplacian graph" + ids + " --handle 1:0,0,0",
       "ARAP uses cotangent weights"},
      {"--method fancy" + ids + " --handle 1:0,0,0",
       "--method must be one of laplacian, arap, stretch; got 'fancy'"},
      {"--method stretch --axis w", "--axis must be one of x, y, z; got 'w'"},
      {"--method stretch --handle 1:0,0,0", "unknown option --handle"},
      {"--iterations 3 --method stretch", "unknown option --iterations"},
      {"--iterations 3" + ids + " --handle 1:0,0,0", "unknown option --iterations"},
      {"--method arap --iterations 0" + ids + " --handle 1:0,0,0",
       "--iterations must be at least 1, got 0"},
      // The old spellings are unknown options.
      {"--method stretch --stretch x:0.5", "unknown option --stretch"},
      {ids + " --roi-file " + roi + " --handle 1:0,0,0", "unknown option --roi-file"},
  };
  for (const auto& [arguments, message] : cases) {
    const auto result = test::run_lapmesh("edit " + mesh + arguments + out);
    EXPECT_EQ(result.status, 2) << arguments << "\n" << result.output;
    EXPECT_NE(result.output.find(message), std::string::npos) << arguments << "\n" << result.output;
  }
  const auto result = test::run_lapmesh("edit " + mesh + "--method stretch --axis x");
  EXPECT_EQ(result.status, 2);
  EXPECT_NE(result.output.find("--out OUT is required"), std::string::npos) << result.output;
}

}  // namespace
}  // namespace lapmesh
