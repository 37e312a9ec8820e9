#include <gtest/gtest.h>

#include <cstring>
#include <nlohmann/json.hpp>

#include "io_support.h"
#include "lapmesh/io/write_mesh.h"

namespace lapmesh {
namespace {

using test::contains;
using test::read_error;

// Each triangle's corner positions, row by row: geometry independent of vertex numbering.
Eigen::MatrixX3d corners(const Mesh& mesh) {
  Eigen::MatrixX3d out(mesh.face_count() * 3, 3);
  for (int f = 0; f < mesh.face_count(); ++f)
    for (int k = 0; k < 3; ++k) out.row(3 * f + k) = mesh.positions.row(mesh.triangles(f, k));
  return out;
}

Mesh thirds_sample() {
  Mesh mesh = test::colored_sample();
  mesh.positions *= 1.0 / 3.0;  // digits that need all 17 significant figures
  return mesh;
}

TEST(FormatRoundTrip, ObjPlyOffAreBitExact) {
  const Mesh mesh = thirds_sample();
  for (MeshFormat format : {MeshFormat::obj, MeshFormat::ply, MeshFormat::off}) {
    const std::string bytes = write_mesh(mesh, format);
    EXPECT_EQ(detect_format(bytes), format);
    const Mesh back = read_mesh(bytes);
    EXPECT_EQ(back.positions, mesh.positions) << to_string(format);
    EXPECT_EQ(back.triangles, mesh.triangles) << to_string(format);
    ASSERT_EQ(back.colors.rows(), mesh.vertex_count()) << to_string(format);
    EXPECT_LE((back.colors - mesh.colors).cwiseAbs().maxCoeff(), 0.5 / 255 + 1e-12)
        << to_string(format);
  }
}

// OBJ's declared count is the triangles the reader makes: a quad is two, a pentagon three (a
// count of f lines said 3 where 6 are read, and the server reserved memory for half of them).
TEST(DeclaredFaceCount, ObjCountsTheTrianglesOfItsPolygons) {
  const std::string obj =
      "# a triangle, a quad and a pentagon\n"
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
      "f 1 2 3\n"
      "  f\t1/1 2/2  3/3 4/4\r\n"
      "f 1//1 2//1 3//1 4//1 5//1 \n"
      "fo 1 2 3\n";  // another keyword, not a face (the reader skips it)
  const Mesh mesh = read_mesh(obj, "polygons.obj");
  ASSERT_EQ(mesh.face_count(), 6);
  EXPECT_EQ(declared_face_count(obj, MeshFormat::obj), 6u);
  EXPECT_EQ(declared_face_count("f 1 2 3 4 5 6 7 8", MeshFormat::obj), 6u);  // no final newline
}

// The declared counts equal the faces each writer wrote (a triangle is one face), and a header
// is believed without its data: the check runs before the parse.
TEST(DeclaredFaceCount, EqualsTheFacesWrittenAndReadsHeadersOnly) {
  const Mesh mesh = thirds_sample();
  const auto faces = static_cast<std::uint64_t>(mesh.face_count());
  for (MeshFormat format : {MeshFormat::obj, MeshFormat::ply, MeshFormat::off, MeshFormat::stl})
    EXPECT_EQ(declared_face_count(write_mesh(mesh, format), format), faces) << to_string(format);
  EXPECT_EQ(declared_face_count("OFF\n3 2001 0\n0 0 0\n", MeshFormat::off), 2001u);
  EXPECT_EQ(declared_face_count("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                "element face 7\nproperty list uchar int vertex_indices\n"
                                "end_header\n",
                                MeshFormat::ply),
            7u);
  // Nothing declared, or a header the reader will refuse with its reason.
  EXPECT_EQ(declared_face_count(write_mesh(mesh, MeshFormat::glb), MeshFormat::glb), faces);
  EXPECT_EQ(declared_face_count("solid t\nendsolid t\n", MeshFormat::stl), std::nullopt);
  EXPECT_EQ(declared_face_count("OFF\n3 -1 0\n", MeshFormat::off), std::nullopt);
  EXPECT_EQ(declared_face_count("ply\nformat ascii 1.0\nelement face 3\n", MeshFormat::ply),
            std::nullopt);
}

// GLB bytes whose scene has `instances` nodes naming the file's one mesh: the reader flattens
// each node into its own copy.
std::string instanced_glb(const std::string& glb, int instances) {
  std::uint32_t json_length = 0;
  std::memcpy(&json_length, glb.data() + 12, 4);
  nlohmann::json gltf = nlohmann::json::parse(glb.substr(20, json_length));
  gltf["nodes"] = nlohmann::json::array();
  gltf["scenes"] = {{{"nodes", nlohmann::json::array()}}};
  gltf["scene"] = 0;
  for (int i = 0; i < instances; ++i) {
    gltf["nodes"].push_back({{"mesh", 0}, {"translation", {i, 0, 0}}});
    gltf["scenes"][0]["nodes"].push_back(i);
  }
  std::string text = gltf.dump();
  text.resize((text.size() + 3) / 4 * 4, ' ');
  const std::string rest = glb.substr(20 + json_length);
  std::string out = glb.substr(0, 12);
  const auto put32 = [&out](std::uint32_t value) {
    out.append(reinterpret_cast<const char*>(&value), 4);
  };
  put32(static_cast<std::uint32_t>(text.size()));
  put32(0x4E4F534Au);  // "JSON"
  out += text + rest;
  const auto total = static_cast<std::uint32_t>(out.size());
  std::memcpy(out.data() + 8, &total, 4);
  return out;
}

// A mesh named by many nodes is read once per node: the declared counts say so before the parse,
// which is what lets a server refuse a small file that would flatten to gigabytes.
TEST(DeclaredFaceCount, GltfCountsEveryInstanceAsTheReaderFlattensThem) {
  const Mesh mesh = thirds_sample();
  const std::string glb = write_mesh(mesh, MeshFormat::glb);
  const std::string seven = instanced_glb(glb, 7);
  const Mesh read = read_mesh(seven);  // the reader is the truth the counts must agree with
  ASSERT_EQ(read.face_count(), 7 * mesh.face_count());
  EXPECT_EQ(declared_face_count(seven, MeshFormat::glb),
            static_cast<std::uint64_t>(read.face_count()));
  EXPECT_EQ(declared_vertex_count(seven, MeshFormat::glb),
            static_cast<std::uint64_t>(read.vertex_count()));
  // Counted from the JSON alone: a hundred thousand instances cost no parse.
  const std::string many = instanced_glb(glb, 100000);
  EXPECT_EQ(declared_vertex_count(many, MeshFormat::glb),
            100000u * static_cast<std::uint64_t>(mesh.vertex_count()));
  // A text glTF; unreadable JSON declares nothing; other formats declare no vertex count here.
  EXPECT_EQ(
      declared_face_count(
          R"({"accessors":[{"count":30}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]})",
          MeshFormat::gltf),
      10u);
  EXPECT_EQ(declared_vertex_count("{not json", MeshFormat::gltf), std::nullopt);
  EXPECT_EQ(declared_vertex_count(write_mesh(mesh, MeshFormat::obj), MeshFormat::obj),
            std::nullopt);
}

TEST(FormatRoundTrip, StlKeepsFloat32GeometryAndWeldsCorners) {
  const Mesh mesh = thirds_sample();
  const Mesh corners_read = read_mesh(write_mesh(mesh, MeshFormat::stl));
  EXPECT_EQ(corners_read.vertex_count(), 3 * mesh.face_count());  // every corner its own vertex
  const Mesh back = clean_mesh(corners_read);
  EXPECT_EQ(back.vertex_count(), mesh.vertex_count());  // cleaning welds them back together
  EXPECT_EQ(corners(back), corners(mesh).cast<float>().cast<double>());
}

TEST(FormatRoundTrip, DracoFileWithinQuantisation) {
  const Mesh mesh = thirds_sample();
  const Mesh back = read_mesh(write_mesh(mesh, MeshFormat::drc));
  EXPECT_EQ(back.triangles, mesh.triangles);
  const double range =
      (mesh.positions.colwise().maxCoeff() - mesh.positions.colwise().minCoeff()).maxCoeff();
  EXPECT_LE((back.positions - mesh.positions).cwiseAbs().maxCoeff(),
            0.5001 * range / ((1 << 14) - 1));
}

TEST(FormatRoundTrip, SharedMeshesThroughEveryWritableFormat) {
  const Mesh mesh = read_mesh_file(test::test_mesh("fandisk.obj"));
  for (MeshFormat format : {MeshFormat::obj, MeshFormat::ply, MeshFormat::off, MeshFormat::stl,
                            MeshFormat::glb, MeshFormat::drc}) {
    const Mesh back = clean_mesh(read_mesh(write_mesh(mesh, format)));  // STL: welded here
    EXPECT_EQ(back.face_count(), mesh.face_count()) << to_string(format);
    EXPECT_EQ(back.vertex_count(), mesh.vertex_count()) << to_string(format);
  }
}

TEST(PlyReader, AsciiWithTristripsAndColours) {
  // Two strips: 0 1 2 3 3 (two triangles, the second flipped, then a zero-area one that must be
  // skipped) and, after a restart, 1 4 3.
  const std::string ply =
      "ply\r\nformat ascii 1.0\r\ncomment from a scanner\r\nelement vertex 5\r\n"
      "property float x\r\nproperty float y\r\nproperty float z\r\n"
      "property uchar red\r\nproperty uchar green\r\nproperty uchar blue\r\n"
      "element tristrips 1\r\nproperty list int int vertex_indices\r\nend_header\r\n"
      "0 0 0 255 0 0\r\n1 0 0 0 255 0\r\n0 1 0 0 0 255\r\n1 1 0 255 255 255\r\n2 1 0 0 0 0\r\n"
      "9 0 1 2 3 3 -1 1 4 3\r\n";
  const Mesh mesh = read_mesh(ply);
  Eigen::MatrixX3i expected(3, 3);
  expected << 0, 1, 2, 2, 1, 3, 1, 4, 3;
  EXPECT_EQ(mesh.triangles, expected);
  EXPECT_EQ(mesh.positions.row(4), Eigen::RowVector3d(2, 1, 0));
  ASSERT_EQ(mesh.colors.rows(), 5);
  EXPECT_EQ(mesh.colors.row(1), Eigen::RowVector3d(0, 1, 0));
}

std::string big_endian_ply() {
  std::string body;
  auto put_be = [&](const auto& value) {
    char raw[sizeof value];
    std::memcpy(raw, &value, sizeof value);
    for (size_t i = sizeof value; i-- > 0;) body += raw[i];
  };
  for (double v : {0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.25}) put_be(v);
  put_be(static_cast<uint8_t>(4));
  for (int32_t i : {0, 1, 3, 2}) put_be(i);
  return "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\n"
         "property double y\nproperty double z\nelement face 1\n"
         "property list uchar int vertex_index\nend_header\n" +
         body;
}

TEST(PlyReader, BinaryBigEndianQuad) {
  const Mesh mesh = read_mesh(big_endian_ply());
  EXPECT_EQ(mesh.positions(3, 2), 0.25);
  Eigen::MatrixX3i expected(2, 3);
  expected << 0, 1, 3, 0, 3, 2;
  EXPECT_EQ(mesh.triangles, expected);
}

TEST(PlyReader, BadInputNamesTheProblem) {
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
      "end_header\n";
  const std::string truncated = header + std::string(310 * 12 + 5, '\0');
  EXPECT_EQ(read_error(truncated), "PLY: file truncated: expected 1000 vertices, got data for 310");
  std::string short_faces = header + std::string(1000 * 12, '\0') + std::string("\x03\0\0\0\0", 5);
  EXPECT_EQ(read_error(short_faces), "PLY: file truncated: expected 1 faces, got data for 0");

  const std::string ascii =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  EXPECT_EQ(read_error(ascii + "0 0 0\n1 0 0\n"),
            "PLY: file truncated: expected 3 vertices, got data for 2");
  EXPECT_EQ(read_error(ascii + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"),
            "PLY line 13: face 0: vertex index 7 out of range (3 vertices)");
  EXPECT_EQ(read_error(ascii + "0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n"),
            "PLY line 13: face 0: vertex index -1 out of range (3 vertices)");
  EXPECT_EQ(read_error(ascii + "0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n"),
            "PLY line 11: expected a number for property 'y', found 'zero'");
  EXPECT_TRUE(contains(read_error(ascii + "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n"),
                       "PLY: vertex 1 has a non-finite coordinate"));
  EXPECT_TRUE(contains(read_error(ascii + "0 0 0\n1 1e999 0\n0 1 0\n3 0 1 2\n"), "non-finite"));
  const std::string no_faces =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  EXPECT_EQ(read_error(no_faces), "PLY: the file contains no faces (3 vertices but no triangles)");
  EXPECT_EQ(read_error("ply\nformat ascii 1.0\nelement vertex 3\n"),
            "PLY: the header has no end_header line");
  EXPECT_EQ(read_error("ply\nformat zip 1.0\nend_header\n"), "PLY line 2: unknown format 'zip'");

  // A header claiming 2^31 vertices in a 200-byte file fails at once, without allocating.
  std::string huge =
      "ply\nformat binary_little_endian 1.0\nelement vertex 2147483648\nproperty double x\n"
      "property double y\nproperty double z\nend_header\n";
  huge.resize(200, '\0');
  EXPECT_EQ(read_error(huge), "PLY: file truncated: expected 2147483648 vertices, got data for 3");
  EXPECT_EQ(
      read_error(
          "ply\nformat ascii 1.0\nelement vertex 2147483648\nproperty double x\nend_header\n"),
      "PLY: too many vertices (2147483648)");
  const std::string huge_ascii =
      "ply\nformat ascii 1.0\nelement vertex 2147483647\nproperty double x\n"
      "property double y\nproperty double z\nend_header\n0 0 0\n1 0 0\n";
  EXPECT_EQ(read_error(huge_ascii),
            "PLY: file truncated: expected 2147483647 vertices, got data for 2");
}

TEST(OffReader, ColoursCommentsAndPolygons) {
  const std::string off =
      "COFF # coloured\n# a comment line\n5 2 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n"
      "1 1 0 0 0 255 255\n0 1 0 255 255 255 255\n2 2 2 0 0 0 255\n4 0 1 2 3 10 20 30\n3 1 4 2\n";
  const Mesh mesh = read_mesh(off);
  Eigen::MatrixX3i expected(3, 3);
  expected << 0, 1, 2, 0, 2, 3, 1, 4, 2;
  EXPECT_EQ(mesh.triangles, expected);
  ASSERT_EQ(mesh.colors.rows(), 5);
  EXPECT_EQ(mesh.colors.row(2), Eigen::RowVector3d(0, 0, 1));
}

TEST(OffReader, BadInputNamesTheProblem) {
  EXPECT_EQ(read_error("OFF\n3 1 0\n0 0 0\n1 0 0\n"),
            "OFF: file truncated: expected 3 vertices, got 2");
  EXPECT_EQ(read_error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"),
            "OFF line 6: face index 3 out of range (3 vertices)");
  EXPECT_EQ(read_error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n"),
            "OFF line 6: face index -1 out of range (3 vertices)");
  EXPECT_EQ(read_error("OFF\n3 1 0\n0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n"),
            "OFF line 4: expected a number for a vertex coordinate, found 'x'");
  EXPECT_TRUE(contains(read_error("OFF\n3 1 0\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n"),
                       "OFF: vertex 1 has a non-finite"));
  EXPECT_EQ(read_error("OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n"),
            "OFF: the file contains no faces (3 vertices but no triangles)");
  EXPECT_EQ(read_error("OFF\n2000000000 1 0\n0 0 0\n"),
            "OFF: file truncated: expected 2000000000 vertices, got 1");
}

TEST(StlReader, AsciiWeldsSharedCorners) {
  const std::string stl =
      "solid square\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n"
      "   vertex 1 1 0\n  endloop\n endfacet\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n"
      "   vertex 1 1 0\n   vertex -0 1 0\n  endloop\n endfacet\nendsolid square\n";
  EXPECT_EQ(read_mesh(stl).vertex_count(), 6);  // each corner, until cleaning welds them
  const Mesh mesh = clean_mesh(read_mesh(stl));
  EXPECT_EQ(mesh.vertex_count(), 4);
  Eigen::MatrixX3i expected(2, 3);
  expected << 0, 1, 2, 0, 2, 3;
  EXPECT_EQ(mesh.triangles, expected);
  EXPECT_EQ(read_error("solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 0\n vertex 1 0 0\n "
                       "endloop\n endfacet\nendsolid\n"),
            "STL line 6: a facet needs at least 3 vertices, found 2");
  EXPECT_EQ(read_error("solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 0\n vertex 1 q 0\n"),
            "STL line 5: expected a number for y, found 'q'");
}

TEST(StlReader, TruncatedBinaryIsReported) {
  const Mesh mesh = read_mesh_file(test::test_mesh("hand_lowres.obj"));
  std::string stl = write_mesh(mesh, MeshFormat::stl);
  stl.resize(stl.size() - 20);
  EXPECT_EQ(read_error(stl, "hand.stl"),
            "STL: file truncated or corrupt: the binary header claims 1602 triangles (80184 bytes) "
            "but the file has 80164 bytes");
  EXPECT_EQ(read_error(stl.substr(0, 50), "hand.stl"),
            "STL: file truncated: 50 bytes is shorter than the 84-byte binary header");
}

TEST(FormatDetection, ContentWinsOverTheName) {
  const Mesh mesh = test::colored_sample();
  EXPECT_EQ(detect_format(write_mesh(mesh, MeshFormat::ply), "mesh.obj"), MeshFormat::ply);
  EXPECT_EQ(detect_format(write_mesh(mesh, MeshFormat::off), "mesh.stl"), MeshFormat::off);
  EXPECT_EQ(detect_format(write_mesh(mesh, MeshFormat::stl), "upload"), MeshFormat::stl);
  EXPECT_EQ(detect_format(write_mesh(mesh, MeshFormat::glb), "mesh.ply"), MeshFormat::glb);
  EXPECT_EQ(detect_format(write_mesh(mesh, MeshFormat::drc), "upload"), MeshFormat::drc);
  EXPECT_EQ(detect_format("solid cube\nfacet normal 0 0 1\n"), MeshFormat::stl);
  EXPECT_EQ(detect_format("{\"asset\":{\"version\":\"2.0\"}}"), MeshFormat::gltf);
  EXPECT_EQ(read_error(""), "the file is empty");
  EXPECT_EQ(read_error("\x01\x02\x03 garbage"),
            "unrecognised mesh format: expected OBJ, OFF, PLY, STL, glTF, GLB or Draco content");
}

}  // namespace
}  // namespace lapmesh
