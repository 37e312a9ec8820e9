#include <gtest/gtest.h>

#include "lapmesh/error.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/io/write_mesh.h"
#include "support.h"

namespace lapmesh {
namespace {

std::string error_of(const std::string& bytes, const std::string& name = "input.obj") {
  try {
    read_mesh(bytes, name);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(ObjReader, ReadsSharedMeshes) {
  const Mesh spot = read_mesh_file(test::test_mesh("spot.obj"));  // f v//vn
  EXPECT_EQ(spot.vertex_count(), 11533);
  EXPECT_EQ(spot.face_count(), 23062);
  const Mesh fandisk = read_mesh_file(test::test_mesh("fandisk.obj"));  // 1e-06 coordinates
  EXPECT_EQ(fandisk.vertex_count(), 6475);
}

TEST(ObjReader, TriangulatesPolygonsAndResolvesNegativeIndices) {
  const Mesh quad = read_mesh("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n");
  ASSERT_EQ(quad.face_count(), 2);
  Eigen::MatrixX3i expected(2, 3);
  expected << 0, 1, 2, 0, 2, 3;
  EXPECT_EQ(quad.triangles, expected);
}

TEST(ObjReader, BadInputNamesTheProblemAndTheLine) {
  EXPECT_EQ(error_of(""), "the file is empty");
  EXPECT_EQ(error_of("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9001\n"),
            "OBJ line 4: face index 9001 out of range (3 vertices)");
  EXPECT_EQ(error_of("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n"),
            "OBJ line 4: face index -4 out of range (3 vertices)");
  EXPECT_EQ(error_of("v 0 0 0\nv 1 zero 0\n"), "OBJ line 2: expected a number for y, found 'zero'");
  EXPECT_EQ(error_of("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n"),
            "OBJ line 4: a face needs at least 3 vertices, found 2");
  EXPECT_EQ(error_of("v 0 0 0\nv 1 0 0\n"),
            "OBJ: the file contains no faces (2 vertices but no triangles)");
  EXPECT_NE(error_of("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n").find("vertex 1 has a non-finite"),
            std::string::npos);
  EXPECT_NE(error_of("v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n").find("non-finite"),
            std::string::npos);
  EXPECT_EQ(error_of("\x01\x02garbage", "upload"),
            "unrecognised mesh format: expected OBJ, OFF, PLY, STL, glTF, GLB or Draco content");
}

TEST(ObjWriter, RoundTripIsBitExact) {
  Mesh mesh = read_mesh_file(test::test_mesh("spot_low_resolution.obj"));
  mesh.positions *= 1.0 / 3.0;  // digits that need all 17 significant figures
  const Mesh back = read_mesh(write_mesh(mesh, MeshFormat::obj));
  EXPECT_EQ(back.positions, mesh.positions);
  EXPECT_EQ(back.triangles, mesh.triangles);
}

}  // namespace
}  // namespace lapmesh
