#include <gtest/gtest.h>

#include <fstream>

#include "io_support.h"
#include "lapmesh/io/write_mesh.h"

namespace lapmesh {
namespace {

Eigen::MatrixX3d as_float32(const Eigen::MatrixX3d& values) {
  return values.cast<float>().cast<double>();
}

void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// Draco quantises each coordinate to a grid of 2^bits - 1 steps over the largest extent.
double draco_tolerance(const Mesh& mesh, int bits) {
  const double range =
      (mesh.positions.colwise().maxCoeff() - mesh.positions.colwise().minCoeff()).maxCoeff();
  return 0.5 * range / ((1 << bits) - 1) * 1.0001 + 1e-7 * range;
}

TEST(GlbWriter, RoundTripKeepsGeometryAtFloat32) {
  const Mesh mesh = test::colored_sample();
  const Mesh back = read_mesh(write_mesh(mesh, MeshFormat::glb));
  EXPECT_EQ(back.positions, as_float32(mesh.positions));
  EXPECT_EQ(back.triangles, mesh.triangles);
  ASSERT_EQ(back.colors.rows(), mesh.vertex_count());
  EXPECT_EQ(back.colors, as_float32(mesh.colors));
}

TEST(GlbWriter, DracoRoundTripKeepsOrderWithinQuantisation) {
  Mesh mesh = test::colored_sample();
  for (int bits : {11, 14}) {
    WriteOptions options;
    options.draco = true;
    options.position_bits = bits;
    const std::string draco = write_mesh(mesh, MeshFormat::glb, options);
    const Mesh back = read_mesh(draco);
    ASSERT_EQ(back.vertex_count(), mesh.vertex_count());
    EXPECT_EQ(back.triangles, mesh.triangles);
    const double error = (back.positions - mesh.positions).cwiseAbs().maxCoeff();
    EXPECT_LE(error, draco_tolerance(mesh, bits)) << bits << " bits";
    EXPECT_GT(error, 0.0);  // it really was quantised
    ASSERT_EQ(back.colors.rows(), mesh.vertex_count());
    EXPECT_LE((back.colors - mesh.colors).cwiseAbs().maxCoeff(), 1.0 / 255);
  }
  WriteOptions bad;
  bad.draco = true;
  bad.position_bits = 0;
  EXPECT_THROW(write_mesh(mesh, MeshFormat::glb, bad), ParameterError);
  EXPECT_THROW(write_mesh(mesh, MeshFormat::obj, WriteOptions{true, 14}), ParameterError);
}

TEST(GlbWriter, DracoIsSmallerThanPlainGlb) {
  const Mesh mesh = read_mesh_file(test::test_mesh("spot.obj"));
  const size_t plain = write_mesh(mesh, MeshFormat::glb).size();
  const size_t draco = write_mesh(mesh, MeshFormat::glb, WriteOptions{true, 14}).size();
  EXPECT_LT(draco * 2, plain);
}

TEST(GlbWriter, PassesTheKhronosValidator) {
  test::TempDir dir;
  std::string files;
  int count = 0;
  auto add = [&](const Mesh& mesh, bool draco) {
    const std::string path = dir / ("mesh" + std::to_string(count++) + ".glb");
    write_file(path, write_mesh(mesh, MeshFormat::glb, WriteOptions{draco, 14}));
    files += " " + path;
  };
  for (const char* name : {"hand_lowres.obj", "fandisk.obj"}) {
    const Mesh mesh = read_mesh_file(test::test_mesh(name));
    add(mesh, false);
    add(mesh, true);
  }
  add(test::colored_sample(), false);
  add(test::colored_sample(), true);
  const auto result = test::validate_gltf(files);
  EXPECT_EQ(result.status, 0) << result.output;
  EXPECT_EQ(std::count(result.output.begin(), result.output.end(), '\n') >= count, true)
      << result.output;

  // The check can fail: a GLB whose POSITION max no longer matches its data.
  std::string broken = read_file_bytes(dir / "mesh0.glb");
  const size_t max = broken.find("\"max\":[");
  ASSERT_NE(max, std::string::npos);
  broken[max + 7] = broken[max + 7] == '9' ? '8' : '9';
  write_file(dir / "broken.glb", broken);
  const auto rejected = test::validate_gltf(dir / "broken.glb");
  EXPECT_EQ(rejected.status, 1) << rejected.output;
  EXPECT_TRUE(test::contains(rejected.output, "ACCESSOR_")) << rejected.output;
}

// One triangle's positions in a buffer, used by the hand-written files below.
const std::string kTriangle = test::floats({0, 0, 0, 1, 0, 0, 0, 1, 0});

TEST(GltfReader, AppliesNodeTransformsFromAnEmbeddedBuffer) {
  // The mesh is used by a parent node (translation + scale) and by its child (a matrix that
  // mirrors x, so its triangle's winding must be swapped back).
  const std::string json = R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
    "nodes":[{"mesh":0,"translation":[10,0,0],"scale":[2,2,2],"children":[1]},
             {"mesh":0,"matrix":[-1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,5,1]}],
    "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
                  "min":[0,0,0],"max":[1,1,0]}],
    "bufferViews":[{"buffer":0,"byteLength":36}],
    "buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,)" +
                           test::base64(kTriangle) + R"("}]})";
  const Mesh mesh = read_mesh(json, "scene.gltf");
  ASSERT_EQ(mesh.vertex_count(), 6);
  Eigen::MatrixX3d expected(6, 3);
  expected << 10, 0, 0, 12, 0, 0, 10, 2, 0,  // parent: scale 2, then translate
      10, 0, 10, 8, 0, 10, 10, 2, 10;        // child: parent * (mirror x, z += 5)
  EXPECT_LT((mesh.positions - expected).cwiseAbs().maxCoeff(), 1e-12);
  Eigen::MatrixX3i triangles(2, 3);
  triangles << 0, 1, 2, 3, 5, 4;
  EXPECT_EQ(mesh.triangles, triangles);
}

std::string triangle_gltf(const std::string& nodes) {
  return R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[)" + nodes +
         R"(],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}],
    "bufferViews":[{"buffer":0,"byteLength":36}],
    "buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,)" +
         test::base64(kTriangle) + R"("}]})";
}

TEST(GltfReader, DeepHierarchiesAndCycles) {
  // A chain of 20000 nodes, each moving x by 1: no recursion limit, every transform applied.
  std::string chain;
  const int depth = 20000;
  for (int i = 0; i < depth; ++i)
    chain += (i ? "," : "") + std::string(R"({"translation":[1,0,0],)") +
             (i + 1 < depth ? "\"children\":[" + std::to_string(i + 1) + "]}" : "\"mesh\":0}");
  const Mesh mesh = read_mesh(triangle_gltf(chain));
  EXPECT_EQ(mesh.positions(0, 0), depth);
  EXPECT_EQ(test::read_error(triangle_gltf(R"({"mesh":0,"children":[1]},{"children":[0]})")),
            "glTF: node 0 has more than one parent");
  EXPECT_EQ(test::read_error(triangle_gltf(R"({"mesh":0,"children":[7]})")),
            "glTF: node index 7 out of range (1 nodes)");
}

std::string one_primitive_glb(const std::string& primitive, const std::string& accessors,
                              const std::string& views, const std::string& bin) {
  return test::make_glb(R"({"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
      "meshes":[{"primitives":[)" +
                            primitive + R"(]}],"accessors":[)" + accessors +
                            R"(],"bufferViews":[)" + views + R"(],"buffers":[{"byteLength":)" +
                            std::to_string((bin.size() + 3) / 4 * 4) + "}]}",
                        bin);
}

TEST(GltfReader, ReadsNonIndexedStripAndFanPrimitives) {
  const std::string quad = test::floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0});
  const std::string accessor = R"({"bufferView":0,"componentType":5126,"count":4,"type":"VEC3"})";
  const std::string view = R"({"buffer":0,"byteLength":48})";
  const Mesh soup = read_mesh(one_primitive_glb(
      R"({"attributes":{"POSITION":0},"mode":4})",
      R"({"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"})", view, quad));
  EXPECT_EQ(soup.face_count(), 1);
  EXPECT_EQ(soup.triangles.row(0), Eigen::RowVector3i(0, 1, 2));
  const Mesh strip = read_mesh(
      one_primitive_glb(R"({"attributes":{"POSITION":0},"mode":5})", accessor, view, quad));
  ASSERT_EQ(strip.face_count(), 2);
  EXPECT_EQ(strip.triangles.row(1), Eigen::RowVector3i(1, 3, 2));  // odd strip triangle flipped
  const Mesh fan = read_mesh(
      one_primitive_glb(R"({"attributes":{"POSITION":0},"mode":6})", accessor, view, quad));
  ASSERT_EQ(fan.face_count(), 2);
  EXPECT_EQ(fan.triangles.row(1), Eigen::RowVector3i(0, 2, 3));
  // Points and lines only: nothing to read.
  EXPECT_TRUE(
      test::contains(test::read_error(one_primitive_glb(R"({"attributes":{"POSITION":0},"mode":1})",
                                                        accessor, view, quad)),
                     "GLB: no triangle primitives"));
}

// A one-triangle document whose "extras" nests `depth` arrays (and a string of brackets,
// which must not count).
std::string nested_extras(int depth, bool glb) {
  std::string json = R"({"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
    "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}],
    "bufferViews":[{"buffer":0,"byteLength":36}],"buffers":[{"byteLength":36)";
  if (!glb)
    json += R"(,"uri":"data:application/octet-stream;base64,)" + test::base64(kTriangle) + "\"";
  json += R"(}],"asset":{"version":"2.0","extras":{"note":"[[[[\"[[[["}},"extras":)" +
          std::string(depth, '[') + std::string(depth, ']') + "}";
  return glb ? test::make_glb(json, kTriangle) : json;
}

TEST(GltfReader, RefusesDeepJsonNestingBeforeParsing) {
  // 20000 levels overflowed the stack inside tinygltf (issue 11); the limit is 64.
  for (bool glb : {false, true}) {
    const char* what = glb ? "GLB" : "glTF";
    EXPECT_EQ(test::read_error(nested_extras(20000, glb), glb ? "deep.glb" : "deep.gltf"),
              std::string(what) + ": the JSON nests deeper than 64 levels");
    EXPECT_EQ(test::read_error(nested_extras(64, glb), glb ? "deep.glb" : "deep.gltf"),
              std::string(what) + ": the JSON nests deeper than 64 levels");
    // The root object and 63 arrays: exactly at the limit, a valid mesh.
    const Mesh mesh = read_mesh(nested_extras(63, glb), glb ? "ok.glb" : "ok.gltf");
    EXPECT_EQ(mesh.vertex_count(), 3) << what;
    EXPECT_EQ(mesh.face_count(), 1) << what;
  }
}

TEST(GltfReader, BadInputNamesTheProblem) {
  const std::string external =
      R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":36,"uri":"mesh.bin"}]})";
  EXPECT_EQ(test::read_error(external),
            "glTF: refers to the external file 'mesh.bin'; uploads must be self-contained: embed "
            "buffers as data: URIs or use GLB");
  const std::string absolute =
      R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":4,"uri":"/etc/passwd"}]})";
  EXPECT_TRUE(test::contains(test::read_error(absolute), "external file '/etc/passwd'"));

  const std::string accessor = R"({"bufferView":0,"componentType":5126,"count":300,"type":"VEC3"})";
  EXPECT_TRUE(test::contains(
      test::read_error(one_primitive_glb(R"({"attributes":{"POSITION":0}})", accessor,
                                         R"({"buffer":0,"byteLength":36})", kTriangle)),
      "needs more data than its bufferView holds (300 elements, 36 bytes)"));
  const std::string indices =
      test::floats({0}).replace(0, 4, std::string("\x00\x00\x01\x00\x07\x00\x00\x00", 8));
  EXPECT_TRUE(test::contains(
      test::read_error(one_primitive_glb(
          R"({"attributes":{"POSITION":0},"indices":1})",
          R"({"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"},{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"})",
          R"({"buffer":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":6})",
          kTriangle + indices)),
      "index 7 at position 2 out of range (3 vertices in the primitive)"));
  EXPECT_TRUE(test::contains(test::read_error(std::string("glTF\x02\0\0\0", 8)), "GLB:"));
}

}  // namespace
}  // namespace lapmesh
