// The io_formats tests that run the lapmesh binary.
#include <gtest/gtest.h>
#include "cli_support.h"
#include "io/io_support.h"
#include "lapmesh/io/write_mesh.h"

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

}  // namespace
}  // namespace lapmesh
