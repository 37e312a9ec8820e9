// Truncated and bit-flipped versions of a sample file of every format, fed to every reader:
// each must either read a mesh or throw InputError, never crash, hang or throw anything else.
#include <gtest/gtest.h>

#include <functional>
#include <random>

#include "io/formats_internal.h"
#include "io_support.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/primitives.h"

namespace lapmesh {
namespace {

struct Reader {
  const char* name;
  std::function<Mesh(std::string_view)> read;
};

const std::vector<Reader>& every_reader() {
  static const std::vector<Reader> readers = {
      {"read_mesh", [](std::string_view b) { return read_mesh(b); }},
      {"obj", [](std::string_view b) { return io::read_obj(b); }},
      {"off", io::read_off},
      {"ply", io::read_ply},
      {"stl", io::read_stl},
      {"gltf", [](std::string_view b) { return io::read_gltf(b, false); }},
      {"glb", [](std::string_view b) { return io::read_gltf(b, true); }},
      {"drc", [](std::string_view b) { return io::decode_draco(b); }},
  };
  return readers;
}

std::vector<std::pair<std::string, std::string>> samples() {
  Mesh mesh = icosphere(1);
  mesh.colors = (mesh.positions.array() * 0.5 + 0.5).matrix();
  std::vector<std::pair<std::string, std::string>> out;
  for (MeshFormat format : {MeshFormat::obj, MeshFormat::ply, MeshFormat::off, MeshFormat::stl,
                            MeshFormat::glb, MeshFormat::drc})
    out.emplace_back(to_string(format), write_mesh(mesh, format));
  out.emplace_back("Draco GLB", write_mesh(mesh, MeshFormat::glb, WriteOptions{true, 14}));
  // Text variants of the binary formats, and glTF JSON with an embedded buffer.
  std::string ascii_ply =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement tristrips 1\nproperty list int int vertex_indices\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n1 1 0\n6 0 1 2 3 -1 2\n3 0 2 3\n";
  out.emplace_back("ASCII PLY", ascii_ply);
  out.emplace_back(
      "ASCII STL",
      "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
      "endloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\n"
      "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n");
  const std::string triangle = test::floats({0, 0, 0, 1, 0, 0, 0, 1, 0});
  out.emplace_back(
      "glTF",
      R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0,"rotation":[0,0,0.7071,0.7071]}],)"
      R"("meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"accessors":[{"bufferView":0,)"
      R"("componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],)"
      R"("bufferViews":[{"buffer":0,"byteLength":36}],"buffers":[{"byteLength":36,)"
      R"("uri":"data:application/octet-stream;base64,)" +
          test::base64(triangle) + R"("}]})");
  return out;
}

// Returns "" when the reader behaved, else what went wrong.
std::string misbehaviour(const Reader& reader, std::string_view bytes) {
  try {
    reader.read(bytes);
  } catch (const InputError&) {
  } catch (const std::exception& e) {
    return std::string(reader.name) + " threw a non-InputError: " + e.what();
  }
  return {};
}

TEST(ReaderFuzz, TruncatedAndBitFlippedFilesOnlyGiveInputErrors) {
  int variants = 0;
  for (const auto& [name, original] : samples()) {
    // Every sample reads back as itself first, so the variants start from valid files.
    ASSERT_NO_THROW(read_mesh(original)) << name;
    std::mt19937 random(12345);
    for (int trial = 0; trial < 300; ++trial) {
      std::string bytes = original;
      if (trial % 3 == 0) {
        bytes.resize(std::uniform_int_distribution<size_t>(0, bytes.size() - 1)(random));
      } else {
        const int flips = trial % 3 == 1 ? 1 : 8;
        for (int i = 0; i < flips; ++i) {
          const size_t at = std::uniform_int_distribution<size_t>(0, bytes.size() - 1)(random);
          if (i % 2 == 0)
            bytes[at] = static_cast<char>(bytes[at] ^ (1 << (random() % 8)));
          else
            bytes[at] = static_cast<char>(random());  // digits into garbage, counts into huge ones
        }
      }
      ++variants;
      for (const Reader& reader : every_reader()) {
        const std::string problem = misbehaviour(reader, bytes);
        ASSERT_EQ(problem, "") << name << " variant " << trial;
      }
    }
  }
  EXPECT_EQ(variants, 10 * 300);
}

}  // namespace
}  // namespace lapmesh
