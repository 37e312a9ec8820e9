// The input's vertex layout and attributes survive a round trip (lapmesh/io/layout.h): a textured
// GLB keeps its UVs, material and image, every split copy of a welded vertex gets that vertex's new
// position; an OBJ keeps its vt indices.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io_support.h"
#include "lapmesh/clean.h"
#include "lapmesh/io/layout.h"
#include "lapmesh/io/write_mesh.h"

namespace lapmesh {
namespace {

// The textured, flat-shaded GLB of tests/data/textured.
std::string textured_glb() { return test::test_data_dir() + "/textured/icosphere_textured.glb"; }

// A GLB's JSON and BIN chunks.
struct Glb {
  nlohmann::json json;
  std::string bin;
};

Glb split(const std::string& bytes) {
  uint32_t json_length = 0, bin_length = 0;
  std::memcpy(&json_length, bytes.data() + 12, 4);
  std::memcpy(&bin_length, bytes.data() + 20 + json_length, 4);
  return {nlohmann::json::parse(bytes.substr(20, json_length)),
          bytes.substr(28 + json_length, bin_length)};
}

// The float values of a (tightly packed, float) accessor.
std::vector<float> floats_of(const Glb& glb, int accessor) {
  const auto& a = glb.json["accessors"][accessor];
  const auto& view = glb.json["bufferViews"][a["bufferView"].get<int>()];
  const size_t offset = view.value("byteOffset", 0) + a.value("byteOffset", 0);
  static const std::map<std::string, int> components{{"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3}};
  std::vector<float> out(a["count"].get<size_t>() * components.at(a["type"]));
  std::memcpy(out.data(), glb.bin.data() + offset, out.size() * 4);
  return out;
}

// _WELDED_ID's ids (VEC2 of UNSIGNED_SHORT: low half, high half; 0xFFFF 0xFFFF is none, -1).
std::vector<int64_t> welded_ids_of(const Glb& glb, int accessor) {
  const auto& a = glb.json["accessors"][accessor];
  EXPECT_EQ(a["componentType"], 5123);
  EXPECT_EQ(a["type"], "VEC2");
  const auto& view = glb.json["bufferViews"][a["bufferView"].get<int>()];
  const size_t offset = view.value("byteOffset", 0) + a.value("byteOffset", 0);
  std::vector<uint16_t> halves(2 * a["count"].get<size_t>());
  std::memcpy(halves.data(), glb.bin.data() + offset, halves.size() * 2);
  std::vector<int64_t> out(halves.size() / 2);
  for (size_t v = 0; v < out.size(); ++v) {
    const int64_t id = halves[2 * v] + (int64_t{halves[2 * v + 1]} << 16);
    out[v] = id == 0xFFFFFFFF ? -1 : id;
  }
  return out;
}

std::string image_bytes(const Glb& glb) {
  const auto& view = glb.json["bufferViews"][glb.json["images"][0]["bufferView"].get<int>()];
  return glb.bin.substr(view.value("byteOffset", 0), view["byteLength"].get<size_t>());
}

TEST(Layout, TexturedGlbKeepsUvsMaterialImageAndSplitCopiesMoveTogether) {
  const std::string input = read_file_bytes(textured_glb());
  const Mesh raw = read_mesh(input, "in.glb");
  ASSERT_EQ(raw.vertex_count(), 240);  // flat-shaded: every corner its own vertex
  ASSERT_TRUE(raw.layout);
  const Mesh welded = clean_mesh(raw);
  ASSERT_EQ(welded.vertex_count(), 42);  // the icosphere's vertices
  ASSERT_TRUE(welded.layout);

  // New positions per welded vertex, each one different.
  Mesh moved = welded;
  for (int v = 0; v < moved.vertex_count(); ++v) moved.positions.row(v) *= 1.5 + 0.01 * v;
  const std::string output = write_mesh(moved, MeshFormat::glb);

  const Glb in = split(input), out = split(output);
  ASSERT_EQ(out.json["meshes"][0]["primitives"].size(), 1u);
  const auto& primitive = out.json["meshes"][0]["primitives"][0];
  EXPECT_EQ(primitive["material"], 0);
  EXPECT_EQ(out.json["materials"][0]["name"], "checker");
  EXPECT_EQ(out.json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"], 0);
  EXPECT_EQ(out.json["textures"][0]["source"], 0);
  EXPECT_EQ(out.json["samplers"][0]["magFilter"], 9728);
  EXPECT_EQ(out.json["images"][0]["mimeType"], "image/png");
  EXPECT_EQ(image_bytes(out), image_bytes(in));
  const auto& in_primitive = in.json["meshes"][0]["primitives"][0];
  EXPECT_EQ(floats_of(out, primitive["attributes"]["TEXCOORD_0"]),
            floats_of(in, in_primitive["attributes"]["TEXCOORD_0"]));

  // Every split copy has its welded vertex's new position, and says which vertex that is.
  const std::vector<float> positions = floats_of(out, primitive["attributes"]["POSITION"]);
  const std::vector<int64_t> ids = welded_ids_of(out, primitive["attributes"]["_WELDED_ID"]);
  ASSERT_EQ(positions.size(), 3u * 240);
  ASSERT_EQ(ids.size(), 240u);
  for (int v = 0; v < 240; ++v) {
    const int id = welded.input_vertex_ids[v];
    EXPECT_EQ(ids[v], id);
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(positions[3 * v + k], static_cast<float>(moved.positions(id, k))) << v;
  }

  // Read back, the result welds to the same mesh at the new positions.
  const Mesh back = clean_mesh(read_mesh(output, "out.glb"));
  ASSERT_EQ(back.vertex_count(), 42);
  EXPECT_EQ(back.triangles, welded.triangles);
  EXPECT_EQ(back.positions, moved.positions.cast<float>().cast<double>());

  // The Khronos validator finds nothing wrong.
  test::TempDir dir;
  std::ofstream(dir / "textured.glb", std::ios::binary) << output;
  const auto result = test::validate_gltf(dir / "textured.glb");
  EXPECT_EQ(result.status, 0) << result.output;
  EXPECT_TRUE(test::contains(result.output, "0 errors, 0 warnings")) << result.output;

  // A mesh of another vertex count (another topology) is written alone, as before.
  Mesh other = moved;
  other.input_vertex_ids.resize(0);
  EXPECT_EQ(layout_vertex_ids(other).size(), 0);
  EXPECT_FALSE(split(write_mesh(other, MeshFormat::glb)).json.contains("materials"));
}

// Welded ids beyond float32's exact integers (2^24 + 1 rounds to 2^24 there) survive: each is its
// low and high 16 bits, and none (-1) is all ones.
TEST(Layout, WeldedIdsAreExactBeyondFloat32) {
  Eigen::VectorXi ids(7);
  ids << 0, 65535, 65536, (1 << 24) + 1, 0x12345679, std::numeric_limits<int>::max(), -1;
  ASSERT_NE(static_cast<int>(static_cast<float>(ids[3])), ids[3]);  // what the float lost
  const std::vector<uint16_t> pairs = welded_id_pairs(ids);
  const std::vector<uint16_t> expected{0,      0,      0xFFFF, 0,      0,      1,      1,
                                       0x0100, 0x5679, 0x1234, 0xFFFF, 0x7FFF, 0xFFFF, 0xFFFF};
  EXPECT_EQ(pairs, expected);
}

// The largest extent of a primitive's texture coordinates over both axes: Draco quantises
// them on one grid of 2^12 - 1 steps of that extent (kDracoTexcoordBits, formats.md).
float uv_extent(const std::vector<float>& uv) {
  float extent = 0;
  for (int k = 0; k < 2; ++k) {
    float lo = uv[k], hi = uv[k];
    for (size_t i = k; i < uv.size(); i += 2) lo = std::min(lo, uv[i]), hi = std::max(hi, uv[i]);
    extent = std::max(extent, hi - lo);
  }
  return extent;
}

TEST(Layout, DracoGlbKeepsUvsMaterialImageBothWays) {
  const std::string input = read_file_bytes(textured_glb());
  const Mesh welded = clean_mesh(read_mesh(input, "in.glb"));
  Mesh moved = welded;
  for (int v = 0; v < moved.vertex_count(); ++v) moved.positions.row(v) *= 1.5 + 0.01 * v;
  WriteOptions draco;
  draco.draco = true;
  const std::string output = write_mesh(moved, MeshFormat::glb, draco);

  // The layout, compressed: material, image and the welded ids (uncompressed) as without Draco.
  const Glb in = split(input), out = split(output);
  ASSERT_EQ(out.json["meshes"][0]["primitives"].size(), 1u);
  const auto& primitive = out.json["meshes"][0]["primitives"][0];
  const auto& compressed = primitive["extensions"]["KHR_draco_mesh_compression"]["attributes"];
  for (const char* name : {"POSITION", "NORMAL", "TEXCOORD_0"})
    EXPECT_TRUE(compressed.contains(name)) << name << ": " << compressed;
  EXPECT_FALSE(compressed.contains("_WELDED_ID"));
  EXPECT_FALSE(out.json["accessors"][primitive["attributes"]["TEXCOORD_0"].get<int>()].contains(
      "bufferView"));
  EXPECT_EQ(primitive["material"], 0);
  EXPECT_EQ(out.json["materials"][0]["name"], "checker");
  EXPECT_EQ(image_bytes(out), image_bytes(in));
  const std::vector<int64_t> ids = welded_ids_of(out, primitive["attributes"]["_WELDED_ID"]);
  ASSERT_EQ(ids.size(), 240u);
  for (int v = 0; v < 240; ++v) EXPECT_EQ(ids[v], welded.input_vertex_ids[v]);
  test::TempDir dir;
  std::ofstream(dir / "draco.glb", std::ios::binary) << output;
  const auto result = test::validate_gltf(dir / "draco.glb");
  EXPECT_EQ(result.status, 0) << result.output;
  EXPECT_TRUE(test::contains(result.output, "0 errors, 0 warnings")) << result.output;

  // Read back, the Draco GLB keeps its UVs in its layout: each within half a quantisation step
  // of the input's, in the input's vertex order; the positions within half of theirs.
  const Mesh raw = read_mesh(output, "draco.glb");
  ASSERT_EQ(raw.vertex_count(), 240);
  ASSERT_TRUE(raw.layout);
  const Mesh back = clean_mesh(raw);
  ASSERT_EQ(back.vertex_count(), 42);
  EXPECT_EQ(back.triangles, welded.triangles);
  const double position_step = moved.positions.maxCoeff() - moved.positions.minCoeff();
  EXPECT_LT((back.positions - moved.positions).cwiseAbs().maxCoeff(),
            0.5 * position_step / ((1 << draco.position_bits) - 1) + 1e-6);
  const Glb again = split(write_mesh(back, MeshFormat::glb));
  const auto& uncompressed = again.json["meshes"][0]["primitives"][0];
  EXPECT_EQ(uncompressed["material"], 0);
  EXPECT_EQ(image_bytes(again), image_bytes(in));
  const std::vector<float> uv =
      floats_of(in, in.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"]);
  const std::vector<float> uv_back = floats_of(again, uncompressed["attributes"]["TEXCOORD_0"]);
  ASSERT_EQ(uv_back.size(), uv.size());
  const float bound = 0.5f * uv_extent(uv) / ((1 << 12) - 1) + 1e-7f;
  float worst = 0;
  for (size_t i = 0; i < uv.size(); ++i) worst = std::max(worst, std::abs(uv_back[i] - uv[i]));
  EXPECT_LE(worst, bound);
  EXPECT_GT(worst, 0.0f);  // quantised indeed: the values came through Draco
}

TEST(Layout, GltfUvsBecomeObjVtAndReadBackTheSame) {
  const std::string input = read_file_bytes(textured_glb());
  const Mesh raw = read_mesh(input, "in.glb");
  const Mesh welded = clean_mesh(raw);
  Mesh moved = welded;
  moved.positions *= 2.0;
  const std::string obj = write_mesh(moved, MeshFormat::obj);
  EXPECT_TRUE(test::contains(obj, "\nvt ")) << obj.substr(0, 2000);

  // The OBJ read back: the welded mesh at its new positions, and per corner the input's UV with
  // v flipped (OBJ's v = 1 - glTF's v).
  const Mesh back = read_mesh(obj, "out.obj");
  EXPECT_EQ(back.positions, moved.positions);
  EXPECT_EQ(back.triangles, welded.triangles);
  ASSERT_TRUE(back.layout);
  const SourceLayout& layout = *back.layout;
  ASSERT_EQ(layout.corner_texcoords.rows(), raw.face_count());
  const Glb in = split(input);
  const std::vector<float> uv =
      floats_of(in, in.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"]);
  for (int f = 0; f < raw.face_count(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int corner = raw.triangles(f, k), vt = layout.corner_texcoords(f, k);
      ASSERT_GE(vt, 0);
      EXPECT_EQ(static_cast<float>(layout.texcoords(vt, 0)), uv[2 * corner]) << f;
      EXPECT_EQ(static_cast<float>(1.0 - layout.texcoords(vt, 1)), uv[2 * corner + 1]) << f;
    }
}

// A glTF whose triangle primitives include some without triangles: a strip of two indices first,
// then a square (TRIANGLES), a strip of joins only (0 0 1 1), a fan sharing two of the square's
// positions, and a fan of two indices. The empty ones carry no surface; the layout written back
// must still put every layout vertex at its own mesh vertex, its triangles on the mesh's faces.
TEST(Layout, StripsAndFansWithoutTrianglesKeepTheLayoutAligned) {
  struct Part {
    int mode;
    std::vector<float> positions;
    std::vector<uint32_t> indices;
  };
  const std::vector<Part> parts{
      {5, {5, 5, 5, 6, 5, 5}, {0, 1}},
      {4, {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, {0, 1, 2, 0, 2, 3}},
      {5, {7, 7, 7, 8, 7, 7, 7, 8, 7}, {0, 0, 1, 1}},
      {6, {1, 0, 0, 2, 0.5f, 0, 1, 1, 0}, {0, 1, 2}},
      {6, {9, 9, 9, 9, 8, 9}, {1, 0}},
  };
  nlohmann::json json = {{"asset", {{"version", "2.0"}}},
                         {"scene", 0},
                         {"scenes", {{{"nodes", {0}}}}},
                         {"nodes", {{{"mesh", 0}}}},
                         {"materials", {{{"name", "plain"}}}},
                         {"meshes", {{{"primitives", nlohmann::json::array()}}}}};
  std::string bin;
  auto add_accessor = [&](const void* data, size_t bytes, int type, size_t count,
                          const char* kind) {
    json["bufferViews"].push_back(
        {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}});
    bin.append(static_cast<const char*>(data), bytes);
    json["accessors"].push_back({{"bufferView", json["bufferViews"].size() - 1},
                                 {"componentType", type},
                                 {"count", count},
                                 {"type", kind}});
    return json["accessors"].size() - 1;
  };
  for (const Part& part : parts) {
    const size_t position = add_accessor(part.positions.data(), part.positions.size() * 4, 5126,
                                         part.positions.size() / 3, "VEC3");
    const size_t index = add_accessor(part.indices.data(), part.indices.size() * 4, 5125,
                                      part.indices.size(), "SCALAR");
    json["meshes"][0]["primitives"].push_back({{"attributes", {{"POSITION", position}}},
                                               {"indices", index},
                                               {"mode", part.mode},
                                               {"material", 0}});
  }
  json["buffers"] = {{{"byteLength", bin.size()}}};
  const Mesh raw = read_mesh(test::make_glb(json.dump(), bin), "parts.glb");
  ASSERT_TRUE(raw.layout);
  EXPECT_EQ(raw.face_count(), 3);    // the joins are dropped as read
  EXPECT_EQ(raw.vertex_count(), 7);  // the primitives without triangles add no vertices
  const Mesh welded = clean_mesh(raw);
  ASSERT_EQ(welded.face_count(), 3);  // the square's two triangles and the fan's one
  ASSERT_EQ(welded.vertex_count(), 5);
  Mesh moved = welded;
  for (int v = 0; v < moved.vertex_count(); ++v) moved.positions.row(v) *= 1.5 + 0.25 * v;
  const std::string output = write_mesh(moved, MeshFormat::glb);

  // Each layout vertex is at its welded vertex's new position, and the layout's triangles, named
  // by _WELDED_ID, are the mesh's faces in order.
  const Glb out = split(output);
  std::vector<Eigen::RowVector3i> faces;
  size_t layout_vertices = 0;
  for (const auto& primitive : out.json["meshes"][0]["primitives"]) {
    const std::vector<float> positions = floats_of(out, primitive["attributes"]["POSITION"]);
    const std::vector<int64_t> ids = welded_ids_of(out, primitive["attributes"]["_WELDED_ID"]);
    ASSERT_EQ(positions.size(), 3 * ids.size());
    layout_vertices += ids.size();
    for (size_t v = 0; v < ids.size(); ++v) {
      ASSERT_GE(ids[v], 0);
      for (int k = 0; k < 3; ++k)
        EXPECT_EQ(positions[3 * v + k], static_cast<float>(moved.positions(ids[v], k))) << v;
    }
    const auto& a = out.json["accessors"][primitive["indices"].get<int>()];
    ASSERT_EQ(a["componentType"], 5125);
    const auto& view = out.json["bufferViews"][a["bufferView"].get<int>()];
    std::vector<uint32_t> indices(a["count"].get<size_t>());
    std::memcpy(indices.data(),
                out.bin.data() + view.value("byteOffset", 0) + a.value("byteOffset", 0),
                indices.size() * 4);
    for (size_t i = 0; i + 2 < indices.size(); i += 3)
      faces.emplace_back(ids.at(indices[i]), ids.at(indices[i + 1]), ids.at(indices[i + 2]));
  }
  EXPECT_EQ(layout_vertices, static_cast<size_t>(raw.vertex_count()));
  ASSERT_EQ(faces.size(), 3u);
  for (int f = 0; f < 3; ++f) EXPECT_EQ(faces[f], welded.triangles.row(f)) << f;

  // Read back: the same mesh at the new positions; the validator finds nothing wrong.
  const Mesh back = clean_mesh(read_mesh(output, "out.glb"));
  EXPECT_EQ(back.triangles, welded.triangles);
  EXPECT_EQ(back.positions, moved.positions.cast<float>().cast<double>());
  test::TempDir dir;
  std::ofstream(dir / "parts.glb", std::ios::binary) << output;
  const auto result = test::validate_gltf(dir / "parts.glb");
  EXPECT_EQ(result.status, 0) << result.output;
  EXPECT_TRUE(test::contains(result.output, "0 errors, 0 warnings")) << result.output;
}

TEST(Layout, PlainGeometryHasNoLayout) {
  Mesh plain = test::colored_sample();
  EXPECT_TRUE(read_mesh(write_mesh(plain, MeshFormat::glb)).layout);  // COLOR_0 is kept
  plain.colors.resize(0, 3);
  EXPECT_FALSE(read_mesh(write_mesh(plain, MeshFormat::glb)).layout);
  EXPECT_FALSE(read_mesh_file(test::test_mesh("hand_lowres.obj")).layout);  // no vt
}

// The textured GLB with its JSON changed by edit (lengths kept consistent).
std::string edited(const std::string& bytes, const std::function<void(nlohmann::json&)>& edit) {
  Glb glb = split(bytes);
  edit(glb.json);
  std::string text = glb.json.dump();
  text.resize((text.size() + 3) / 4 * 4, ' ');
  std::string out = "glTF";
  auto u32 = [&](uint32_t value) { out.append(reinterpret_cast<const char*>(&value), 4); };
  u32(2);
  u32(static_cast<uint32_t>(12 + 8 + text.size() + 8 + glb.bin.size()));
  u32(static_cast<uint32_t>(text.size()));
  out += "JSON" + text;
  u32(static_cast<uint32_t>(glb.bin.size()));
  out += std::string("BIN\0", 4) + glb.bin;
  return out;
}

TEST(Layout, HostileAttributesAreRefusedWithAReason) {
  const std::string input = read_file_bytes(textured_glb());
  auto refused = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& words) {
    try {
      read_mesh(edited(input, edit), "in.glb");
      ADD_FAILURE() << "accepted; expected: " << words;
    } catch (const InputError& e) {
      EXPECT_TRUE(test::contains(e.what(), words)) << e.what();
    }
  };
  refused(
      [](auto& j) { j["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = 7; },
      "texture 7 out of range");
  refused([](auto& j) { j["textures"][0]["source"] = 3; }, "image 3 out of range");
  refused([](auto& j) { j["meshes"][0]["primitives"][0]["material"] = 2; },
          "material 2 out of range");
  refused([](auto& j) { j["accessors"][1]["count"] = 3; }, "TEXCOORD_0 must be VEC2");
  // Not an image: the JSON's bytes as the image's view.
  refused([](auto& j) { j["bufferViews"][3]["byteOffset"] = 0; }, "neither PNG nor JPEG");
  // The edit leaves the file readable: the check above fails for its reason only.
  EXPECT_NO_THROW(read_mesh(edited(input, [](auto&) {}), "in.glb"));
}

TEST(Layout, HugeImagesAreRefusedUndecoded) {
  std::string input = read_file_bytes(textured_glb());
  const size_t png = input.find("\x89PNG");
  ASSERT_NE(png, std::string::npos);
  const char width[4] = {0, 1, 0, 0};  // 65536 pixels wide
  std::memcpy(input.data() + png + 16, width, 4);
  EXPECT_THROW(
      {
        try {
          read_mesh(input, "in.glb");
        } catch (const InputError& e) {
          EXPECT_TRUE(test::contains(e.what(), "65536 x 2 pixels")) << e.what();
          throw;
        }
      },
      InputError);
}

TEST(Layout, ObjKeepsTexcoordIndices) {
  // Two triangles of a square, split along the diagonal as a UV seam writes them: vertices 3 and 4
  // repeat 0 and 2; vt per corner.
  const std::string obj =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 0 0\nv 1 1 0\nv 0 1 0\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0.5 0.5\nvt 0.25 0.75\nvt 0 1\n"
      "vn 0 0 1\n"
      "f 1/1/1 2/2/1 3/3/1\nf 4/4/1 5/5/1 6/6/1\n";
  const Mesh welded = clean_mesh(read_mesh(obj, "in.obj"));
  ASSERT_EQ(welded.vertex_count(), 4);
  Mesh moved = welded;
  moved.positions.col(2).setConstant(2.0);
  const std::string out = write_mesh(moved, MeshFormat::obj);
  EXPECT_TRUE(test::contains(out, "vt 0.5 0.5\nvt 0.25 0.75\n")) << out;
  EXPECT_FALSE(test::contains(out, "vn")) << out;  // normals are the viewer's to recompute
  // Welded vertex ids are 1 2 3 4 in the order first seen; the seam copies became 1 and 3.
  EXPECT_TRUE(test::contains(out, "f 1/1 2/2 3/3\nf 1/4 3/5 4/6\n")) << out;
  const Mesh back = read_mesh(out, "out.obj");
  EXPECT_EQ(back.positions, moved.positions);
  EXPECT_EQ(back.triangles, welded.triangles);
  // The output keeps its layout in turn.
  ASSERT_TRUE(back.layout);
  EXPECT_EQ(back.layout->corner_texcoords, welded.layout->corner_texcoords);
}

}  // namespace
}  // namespace lapmesh
