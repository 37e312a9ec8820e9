// The io_formats tests that run the lapmesh binary.
#include <gtest/gtest.h>
#include "cli_support.h"
#include "io/io_support.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/primitives.h"

namespace lapmesh {
namespace {

using test::contains;
using test::read_error;

TEST(CliConvert, EveryReadableToEveryWritableFormat) {
  test::TempDir dir;
  const std::string source = test::test_mesh("hand_lowres.obj");
  for (const char* from : {"obj", "ply", "off", "stl", "glb", "drc"}) {
    const std::string in = dir / (std::string("in.") + from);
    ASSERT_EQ(test::run_lapmesh("convert " + source + " " + in).status, 0) << from;
    for (const char* to : {"obj", "ply", "off", "stl", "glb", "drc"}) {
      const std::string out = dir / (std::string("out-") + from + "." + to);
      const auto result = test::run_lapmesh("convert " + in + " " + out);
      ASSERT_EQ(result.status, 0) << from << " -> " << to << ": " << result.output;
      EXPECT_EQ(read_mesh_file(out).face_count(), 1602) << from << " -> " << to;
    }
  }
  const auto draco = test::run_lapmesh("convert " + source + " " + (dir / "d.glb") + " --draco");
  ASSERT_EQ(draco.status, 0) << draco.output;
  EXPECT_EQ(read_mesh_file(dir / "d.glb").face_count(), 1602);
  const auto wrong = test::run_lapmesh("convert " + source + " " + (dir / "d.obj") + " --draco");
  EXPECT_EQ(wrong.status, 2);
  EXPECT_TRUE(contains(wrong.output, "Draco compression applies to GLB output only"))
      << wrong.output;
  const auto unknown = test::run_lapmesh("convert " + source + " " + (dir / "d.xyz"));
  EXPECT_EQ(unknown.status, 2);
  EXPECT_TRUE(contains(unknown.output, "unknown mesh file extension")) << unknown.output;
}

// A flat-shaded hand_lowres (every triangle its own three vertices) is welded by every command
// that reads a mesh, unless --weld says otherwise.
TEST(CliWeld, EveryCommandWeldsUnlessTold) {
  test::TempDir dir;
  const Mesh hand = test::clean_test_mesh("hand_lowres.obj");
  const Mesh split = split_corners(hand);
  const std::string in = dir / "split.obj";
  write_mesh_file(split, in);
  auto info = [&](const std::string& options) {
    const auto result = test::run_lapmesh("info " + in + " --json " + options);
    EXPECT_EQ(result.status, 0) << result.output;
    return nlohmann::json::parse(result.output);
  };
  const auto welded = info("");
  EXPECT_EQ(welded["vertices"], 810);
  EXPECT_EQ(welded["welded_vertices"], 3 * 1602 - 810);
  EXPECT_EQ(welded["components"], 1);
  EXPECT_EQ(info("--weld exact")["vertices"], 810);
  const auto kept = info("--weld off");
  EXPECT_EQ(kept["vertices"], 3 * 1602);
  EXPECT_EQ(kept["welded_vertices"], 0);
  EXPECT_EQ(kept["components"], 1602);
  EXPECT_EQ(info("--weld=1e-6")["vertices"], 810);
  // convert writes what it read: welded by default, split with --weld off.
  ASSERT_EQ(test::run_lapmesh("convert " + in + " " + (dir / "w.ply")).status, 0);
  EXPECT_EQ(read_mesh_file(dir / "w.ply").vertex_count(), 810);
  ASSERT_EQ(test::run_lapmesh("convert " + in + " " + (dir / "s.ply") + " --weld off").status, 0);
  EXPECT_EQ(read_mesh_file(dir / "s.ply").vertex_count(), 3 * 1602);
  // spectrum, operators, filter and edit take it too.
  const auto spectrum =
      test::run_lapmesh("spectrum " + in + " --k 5 --weld off --json " + (dir / "s.json"));
  ASSERT_EQ(spectrum.status, 0) << spectrum.output;
  const auto values = nlohmann::json::parse(std::ifstream(dir / "s.json"));
  EXPECT_EQ(values["vertices"], 3 * 1602);
  EXPECT_EQ(values["eigenvalues"], std::vector<double>(5, 0.0));  // one zero per triangle
  ASSERT_EQ(test::run_lapmesh("operators " + in + " --weld off --out " + (dir / "ops")).status, 0);
  const auto filtered =
      test::run_lapmesh("filter " + in + " --type taubin --weld exact --out " + (dir / "f.obj"));
  EXPECT_EQ(filtered.status, 0) << filtered.output;
  EXPECT_EQ(read_mesh_file(dir / "f.obj").vertex_count(), 810);
  const auto edited =
      test::run_lapmesh("edit " + in + " --method stretch --weld 0 --out " + (dir / "e.obj"));
  EXPECT_EQ(edited.status, 0) << edited.output;
  test::expect_cli_errors(
      "info " + in,
      {{"--weld 0.5", "--weld must be a tolerance from 0 to 0.01 of the bounding-box diagonal"},
       {"--weld fuzzy", "--weld must be \"exact\", \"off\" or a tolerance"}});
}

}  // namespace
}  // namespace lapmesh
