// The OBJ reader's split of a file into runs of lines parsed in parallel (io::read_obj's chunks):
// every split gives the mesh the file describes, whatever line a boundary falls in, and a
// problem anywhere is reported with its line in the file, as one thread reports it. A file on
// disk is read by each chunk's thread through a small buffer (io::read_obj_file): the same mesh
// as read_obj of its bytes, bit for bit.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <optional>
#include <string>

#include "io/formats_internal.h"
#include "lapmesh/error.h"
#include "lapmesh/io/layout.h"
#include "lapmesh/io/read_mesh.h"
#include "support.h"

namespace lapmesh {
namespace {

// A grid strip of `columns` quads written as an OBJ that uses what the reader handles: CRLF and
// LF lines, comments and ignored statements, vt lines and v/vt, v//vn, v/vt/vn corners, negative
// indices reaching back over hundreds of lines, quads (two triangles each), a colour that first
// appears half way, and no newline at the end. Vertex 2c is (c, 0, 0) and 2c + 1 is (c, 1, 0);
// quad c is (2c, 2c + 2, 2c + 3, 2c + 1), its texcoords those of its first corner.
struct Strip {
  std::string text;
  int columns = 0;
};

Strip strip(int columns) {
  Strip s;
  s.columns = columns;
  std::string& t = s.text;
  t += "# a strip\r\nmtllib none.mtl\n";
  for (int c = 0; c <= columns; ++c) {
    const bool colored = c >= columns / 2;
    for (int row = 0; row < 2; ++row) {
      t += "v " + std::to_string(c) + " " + std::to_string(row) + " 0";
      if (colored) t += " 0.5 0.25 1";
      t += c % 3 == 0 ? "\r\n" : "\n";
    }
    t += "vt " + std::to_string(c) + ".5 0.25\n";
  }
  t += "vn 0 0 1\ng strip\n";
  for (int c = 0; c < columns; ++c) {
    const int a = 2 * c + 1, b = a + 2;  // 1-based ids of the quad's bottom corners
    const int vt = c + 1;
    switch (c % 4) {
      case 0:
        t += "f " + std::to_string(a) + "/" + std::to_string(vt) + " " + std::to_string(b) + " " +
             std::to_string(b + 1) + " " + std::to_string(a + 1);
        break;
      case 1:  // negative: back from the last of the 2 (columns + 1) vertices
        t += "f " + std::to_string(a - 2 * (columns + 1) - 1) + "/" +
             std::to_string(vt - (columns + 1) - 1) + "/1 " + std::to_string(b) + "//1 " +
             std::to_string(b + 1) + " " + std::to_string(a + 1);
        break;
      case 2:
        t += "  f\t" + std::to_string(a) + "/" + std::to_string(vt) + "/1 " + std::to_string(b) +
             "/" + std::to_string(vt) + " " + std::to_string(b + 1) + " " + std::to_string(a + 1) +
             " \r";
        break;
      default:
        t += "# a face's comment\nf " + std::to_string(a) + " " + std::to_string(b) + " " +
             std::to_string(b + 1) + " " + std::to_string(a + 1);
    }
    if (c + 1 < columns) t += c % 2 ? "\r\n" : "\n";
  }
  return s;
}

void expect_strip(const Mesh& mesh, const Strip& s, const std::string& what) {
  SCOPED_TRACE(what);
  const int n = 2 * (s.columns + 1);
  ASSERT_EQ(mesh.vertex_count(), n);
  ASSERT_EQ(mesh.face_count(), 2 * s.columns);
  for (int v = 0; v < n; ++v) {
    ASSERT_EQ(mesh.positions.row(v), Eigen::RowVector3d(v / 2, v % 2, 0)) << "vertex " << v;
    const Eigen::RowVector3d color =
        v / 2 >= s.columns / 2 ? Eigen::RowVector3d(0.5, 0.25, 1) : Eigen::RowVector3d(1, 1, 1);
    ASSERT_EQ(mesh.colors.row(v), color) << "vertex " << v;
  }
  ASSERT_TRUE(mesh.layout);
  ASSERT_EQ(mesh.layout->texcoords.rows(), s.columns + 1);
  for (int c = 0; c <= s.columns; ++c)
    ASSERT_EQ(mesh.layout->texcoords.row(c), Eigen::RowVector2d(c + 0.5, 0.25));
  ASSERT_EQ(mesh.layout->corners, mesh.triangles);
  for (int c = 0; c < s.columns; ++c) {
    const int a = 2 * c, b = a + 2;
    ASSERT_EQ(mesh.triangles.row(2 * c), Eigen::RowVector3i(a, b, b + 1)) << "quad " << c;
    ASSERT_EQ(mesh.triangles.row(2 * c + 1), Eigen::RowVector3i(a, b + 1, a + 1)) << "quad " << c;
    const int vt = c % 4 == 3 ? -1 : c;
    const int second = c % 4 == 2 ? c : -1;
    ASSERT_EQ(mesh.layout->corner_texcoords.row(2 * c), Eigen::RowVector3i(vt, second, -1));
    ASSERT_EQ(mesh.layout->corner_texcoords.row(2 * c + 1), Eigen::RowVector3i(vt, -1, -1));
  }
}

std::string error_of(std::string_view bytes, int chunks) {
  try {
    io::read_obj(bytes, chunks);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

// Line `line` (1-based) of text replaced by `replacement`.
std::string with_line(const std::string& text, int line, const std::string& replacement) {
  size_t begin = 0;
  for (int l = 1; l < line; ++l) begin = text.find('\n', begin) + 1;
  const size_t end = text.find('\n', begin);
  return text.substr(0, begin) + replacement + text.substr(end);
}

TEST(ObjParallelRead, EverySplitReadsTheSameMesh) {
  const Strip s = strip(300);
  // 1 to 40 chunks put boundaries inside v, vt, f and comment lines, between the CR and LF
  // of a CRLF, and give some chunks no vertex, no face or nothing at all.
  for (int chunks = 1; chunks <= 40; ++chunks)
    expect_strip(io::read_obj(s.text, chunks), s, std::to_string(chunks) + " chunks");
}

TEST(ObjParallelRead, ALargeFileIsSplitOnItsOwnAndReadTheSame) {
  const Strip s = strip(40000);  // a few MB: several chunks by default
  ASSERT_GT(s.text.size(), std::size_t{3} << 20);
  expect_strip(read_mesh(s.text, "strip.obj"), s, "read_mesh");
}

TEST(ObjParallelRead, AnErrorInALaterChunkNamesItsLineInTheFile) {
  const Strip s = strip(300);
  const int lines = static_cast<int>(std::count(s.text.begin(), s.text.end(), '\n')) + 1;
  const int bad = lines - 40;  // a face line near the end: in the last chunk
  const std::string broken = with_line(s.text, bad, "f 1 2 zero");
  for (int chunks : {1, 2, 3, 7})
    EXPECT_EQ(error_of(broken, chunks),
              "OBJ line " + std::to_string(bad) + ": malformed face index 'zero'")
        << chunks << " chunks";
  // Two problems: the first in the file is reported, whichever chunk finds it.
  const std::string twice = with_line(broken, 100, "v 1 2 three");
  for (int chunks : {1, 2, 5})
    EXPECT_EQ(error_of(twice, chunks), "OBJ line 100: expected a number for z, found 'three'");
}

TEST(ObjParallelRead, IndicesAreInRangeOnlyForTheVerticesReadBeforeTheirLine) {
  // Face lines first, then vertices: a chunk of faces cannot check its indices alone, and
  // counting the vertices of the whole file would wrongly accept them.
  std::string text;
  for (int v = 0; v < 3000; ++v) text += "v " + std::to_string(v) + " 0 0\n";
  text += "f 1 2 3001\n";  // line 3001: vertex 3001 comes later
  for (int v = 0; v < 1000; ++v) text += "v " + std::to_string(v) + " 1 0\n";
  text += "f 1 2 3\n";
  for (int chunks : {1, 2, 4, 9})
    EXPECT_EQ(error_of(text, chunks), "OBJ line 3001: face index 3001 out of range (3000 vertices)")
        << chunks << " chunks";
  // And a negative index reaching back before the first vertex, in a later chunk.
  std::string back = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  for (int k = 0; k < 3000; ++k) back += "# padding so that the face falls in the last chunk\n";
  back += "f -1 -2 -4\n";
  for (int chunks : {1, 2, 6})
    EXPECT_EQ(error_of(back, chunks), "OBJ line 3004: face index -4 out of range (3 vertices)");
  // The extremes of a 64-bit index, in the first chunk and in a later one.
  for (const char* extreme : {"-9223372036854775808", "9223372036854775807"}) {
    const std::string line = std::string("f 1 2 ") + extreme + "\n";
    EXPECT_EQ(error_of("v 0 0 0\nv 1 0 0\nv 0 1 0\n" + line, 1),
              std::string("OBJ line 4: face index ") + extreme + " out of range (3 vertices)");
    for (int chunks : {2, 6})
      EXPECT_EQ(error_of(back.substr(0, back.size() - 11) + line, chunks),
                std::string("OBJ line 3004: face index ") + extreme + " out of range (3 vertices)");
  }
  // A texcoord index likewise.
  std::string vt = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\n";
  for (int k = 0; k < 3000; ++k) vt += "f 1/1 2/1 3/1\n";
  vt += "f 1/1 2/2 3/1\nvt 1 1\n";
  for (int chunks : {1, 2, 6})
    EXPECT_EQ(error_of(vt, chunks),
              "OBJ line 3005: texture coordinate index '2' out of range (1 vt lines)");
}

TEST(ObjParallelRead, AFaceUsesVerticesOfEveryEarlierChunk) {
  // The last face joins the first vertex, one in the middle and the last, by absolute and by
  // negative index: with several chunks they were read by different threads.
  std::string text;
  const int n = 5000;
  for (int v = 0; v < n; ++v)
    text += "v " + std::to_string(v) + " " + std::to_string(v % 7) + " 1\n";
  for (int v = 0; v + 2 < n; v += 2)
    text += "f " + std::to_string(v + 1) + " " + std::to_string(v + 2) + " -" +
            std::to_string(n - v - 2) + "\n";
  text += "f 1 -" + std::to_string(n / 2) + " -1";
  const Mesh one = io::read_obj(text, 1);
  ASSERT_EQ(one.triangles.row(one.face_count() - 1), Eigen::RowVector3i(0, n - n / 2, n - 1));
  for (int v = 0; v + 2 < n; v += 2)
    ASSERT_EQ(one.triangles.row(v / 2), Eigen::RowVector3i(v, v + 1, v + 2));
  for (int chunks : {2, 3, 8, 33}) {
    const Mesh split = io::read_obj(text, chunks);
    EXPECT_EQ(split.positions, one.positions) << chunks;
    EXPECT_EQ(split.triangles, one.triangles) << chunks;
    EXPECT_EQ(split.colors.rows(), 0) << chunks;
    EXPECT_FALSE(split.layout) << chunks;
  }
}

std::string written(const test::TempDir& dir, const std::string& name, const std::string& bytes) {
  const std::string path = dir / name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

// read_obj_file of the file at `path`, or nothing.
std::optional<Mesh> read_file(const std::string& path, int chunks, std::size_t window) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  EXPECT_GE(fd, 0) << path;
  const auto size = static_cast<std::size_t>(::lseek(fd, 0, SEEK_END));
  std::optional<Mesh> mesh = io::read_obj_file(fd, size, chunks, window);
  ::close(fd);
  return mesh;
}

void expect_same(const Mesh& a, const Mesh& b, const std::string& what) {
  SCOPED_TRACE(what);
  // Bit for bit: the coordinates' bytes, not their values (0.0 and -0.0 differ).
  ASSERT_EQ(a.positions.rows(), b.positions.rows());
  EXPECT_EQ(
      std::memcmp(a.positions.data(), b.positions.data(), sizeof(double) * a.positions.size()), 0);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.colors, b.colors);
  ASSERT_EQ(static_cast<bool>(a.layout), static_cast<bool>(b.layout));
  if (!a.layout) return;
  EXPECT_EQ(a.layout->texcoords, b.layout->texcoords);
  EXPECT_EQ(a.layout->corners, b.layout->corners);
  EXPECT_EQ(a.layout->corner_texcoords, b.layout->corner_texcoords);
  EXPECT_EQ(a.layout->vertex_count, b.layout->vertex_count);
}

TEST(ObjFileRead, EveryChunkAndBufferSizeReadsTheFileAsItsBytesAre) {
  const test::TempDir dir;
  const Strip s = strip(2000);
  const std::string path = written(dir, "strip.obj", s.text);
  // Buffers of 1 byte (grown for every line), a few bytes (a boundary in most lines), a line or
  // two, and the default: lines carried across reads, boundaries between CR and LF.
  for (int chunks : {1, 2, 3, 8})
    for (std::size_t window :
         {std::size_t{1}, std::size_t{7}, std::size_t{64}, std::size_t{4096}, io::kObjFileWindow}) {
      const std::string what = std::to_string(chunks) + " chunks, " + std::to_string(window) + " B";
      const std::optional<Mesh> mesh = read_file(path, chunks, window);
      ASSERT_TRUE(mesh) << what;
      expect_same(*mesh, io::read_obj(s.text, chunks), what);
      expect_strip(*mesh, s, what);
    }
}

TEST(ObjFileRead, ALargeFileIsReadByEveryThreadAsItsBytesAre) {
  const test::TempDir dir;
  const Strip s = strip(40000);  // a few MB: several chunks by default (on two or more cores)
  ASSERT_GT(s.text.size(), std::size_t{3} << 20);
  const std::string path = written(dir, "strip.obj", s.text);
  const std::optional<Mesh> streamed = read_file(path, 0, io::kObjFileWindow);
  ASSERT_TRUE(streamed);  // read_mesh_file's path: no problem to leave to read_obj
  expect_same(*streamed, read_mesh(s.text, "strip.obj"), "read_obj_file");
  const Mesh mesh = read_mesh_file(path);
  expect_same(mesh, read_mesh(s.text, "strip.obj"), "read_mesh_file");
  expect_strip(mesh, s, "read_mesh_file");
}

TEST(ObjFileRead, AProblemInAnyChunkIsReportedByItsLineAsForTheBytes) {
  const test::TempDir dir;
  const Strip s = strip(40000);
  const int lines = static_cast<int>(std::count(s.text.begin(), s.text.end(), '\n')) + 1;
  const int bad = lines - 40;  // in the last chunk
  const std::string broken = with_line(s.text, bad, "f 1 2 zero");
  const std::string path = written(dir, "broken.obj", broken);
  for (int chunks : {1, 3}) EXPECT_FALSE(read_file(path, chunks, 4096)) << chunks;
  try {
    read_mesh_file(path);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              path + ": OBJ line " + std::to_string(bad) + ": malformed face index 'zero'");
  }
}

TEST(ObjFileRead, AFileThatOnlyBeginsLikeAnObjIsReadAsWhatItIs) {
  // A binary STL whose 80-byte header reads as an OBJ comment, longer than the start the reader
  // looks at: its size says STL, as it does for its bytes.
  const test::TempDir dir;
  std::string stl(84 + 50 * 200, '\0');
  const std::string header = "# not an OBJ";
  std::memcpy(stl.data(), header.data(), header.size());
  const std::uint32_t count = 200;
  std::memcpy(stl.data() + 80, &count, 4);
  for (std::uint32_t f = 0; f < count; ++f) {
    const float corners[9] = {static_cast<float>(f), 0, 0, static_cast<float>(f) + 1, 0, 0,
                              static_cast<float>(f), 1, 0};
    std::memcpy(stl.data() + 84 + 50 * f + 12, corners, sizeof corners);
  }
  ASSERT_TRUE(io::starts_as_obj(std::string_view(stl).substr(0, 84), 84, "a.obj"));
  EXPECT_FALSE(io::starts_as_obj(std::string_view(stl).substr(0, 84), stl.size(), "a.obj"));
  const Mesh mesh = read_mesh_file(written(dir, "a.obj", stl));
  expect_same(mesh, read_mesh(stl, "a.obj"), "STL");
  EXPECT_EQ(mesh.face_count(), 200);
  // Likewise a glTF (its "asset" may come later) and an ASCII STL (its "facet").
  EXPECT_FALSE(io::starts_as_obj("{ \"accessors\": [", 1 << 20, "a.obj"));
  EXPECT_FALSE(io::starts_as_obj("solid a\n", 1 << 20, "a.obj"));
  EXPECT_FALSE(io::starts_as_obj("    ", 1 << 20, "a.obj"));
  EXPECT_TRUE(io::starts_as_obj("# an OBJ\nv 0 0 0\n", 1 << 20, "a.obj"));
}

}  // namespace
}  // namespace lapmesh
