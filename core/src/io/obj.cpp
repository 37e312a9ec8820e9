#include <charconv>
#include <cstdio>
#include <string>
#include <vector>

#include "io/formats_internal.h"
#include "lapmesh/error.h"

namespace lapmesh::io {
namespace {

class LineCursor {
 public:
  LineCursor(std::string_view line, size_t line_number) : rest_(line), line_(line_number) {}

  std::string_view next_token() {
    size_t begin = rest_.find_first_not_of(" \t\r");
    if (begin == std::string_view::npos) return {};
    size_t end = rest_.find_first_of(" \t\r", begin);
    if (end == std::string_view::npos) end = rest_.size();
    std::string_view token = rest_.substr(begin, end - begin);
    rest_.remove_prefix(end);
    return token;
  }

  double next_double(const char* what) {
    std::string_view token = next_token();
    double value = 0.0;
    auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
    if (token.empty() || ec != std::errc() || end != token.data() + token.size())
      fail(std::string("expected a number for ") + what + ", found '" + std::string(token) + "'");
    return value;
  }

  [[noreturn]] void fail(const std::string& message) const {
    throw InputError("OBJ line " + std::to_string(line_) + ": " + message);
  }

 private:
  std::string_view rest_;
  size_t line_;
};

}  // namespace

Mesh read_obj(std::string_view bytes) {
  std::vector<double> positions, colors;
  std::vector<int> triangles;
  std::vector<long> polygon;
  // Sized by a counting pass (cheap next to parsing): grown by doubling, the vectors held up to
  // twice their final size, and the bytes are in memory too.
  std::size_t vertex_lines = 0, face_lines = 0;
  for (std::size_t at = 0; at < bytes.size();) {
    const std::string_view start = bytes.substr(at, 2);
    if (start == "v " || start == "v\t") ++vertex_lines;
    if (start == "f " || start == "f\t") ++face_lines;
    const std::size_t next = bytes.find('\n', at);
    at = next == std::string_view::npos ? bytes.size() : next + 1;
  }
  positions.reserve(3 * vertex_lines);
  triangles.reserve(3 * face_lines);
  size_t line_number = 0;
  bool any_color = false;  // colours are kept only once one appears (white before it)
  while (!bytes.empty()) {
    ++line_number;
    size_t end = bytes.find('\n');
    std::string_view line = bytes.substr(0, end);
    bytes.remove_prefix(end == std::string_view::npos ? bytes.size() : end + 1);
    LineCursor cursor(line, line_number);
    std::string_view keyword = cursor.next_token();
    if (keyword == "v") {
      for (const char* axis : {"x", "y", "z"}) positions.push_back(cursor.next_double(axis));
      // Optional per-vertex colour "v x y z r g b" (a common extension).
      if (!cursor.next_token().empty()) {
        if (!any_color) colors.assign(positions.size() - 3, 1.0);
        cursor = LineCursor(line, line_number);
        for (int i = 0; i < 4; ++i) cursor.next_token();
        for (const char* channel : {"red", "green", "blue"})
          colors.push_back(cursor.next_double(channel));
        any_color = true;
      } else if (any_color) {
        colors.insert(colors.end(), {1.0, 1.0, 1.0});
      }
    } else if (keyword == "f") {
      polygon.clear();
      const long vertex_count = static_cast<long>(positions.size() / 3);
      for (std::string_view token = cursor.next_token(); !token.empty();
           token = cursor.next_token()) {
        std::string_view index_text = token.substr(0, token.find('/'));
        long index = 0;
        auto [stop, ec] =
            std::from_chars(index_text.data(), index_text.data() + index_text.size(), index);
        if (index_text.empty() || ec != std::errc() ||
            stop != index_text.data() + index_text.size())
          cursor.fail("malformed face index '" + std::string(token) + "'");
        // OBJ indices are 1-based; negative ones count back from the last vertex read so far.
        const long resolved = index > 0 ? index - 1 : vertex_count + index;
        if (index == 0 || resolved < 0 || resolved >= vertex_count)
          cursor.fail("face index " + std::to_string(index) + " out of range (" +
                      std::to_string(vertex_count) + " vertices)");
        polygon.push_back(resolved);
      }
      if (polygon.size() < 3)
        cursor.fail("a face needs at least 3 vertices, found " + std::to_string(polygon.size()));
      for (size_t k = 1; k + 1 < polygon.size(); ++k)
        triangles.insert(triangles.end(),
                         {static_cast<int>(polygon[0]), static_cast<int>(polygon[k]),
                          static_cast<int>(polygon[k + 1])});
    }
    // Other statements (vn, vt, g, o, s, usemtl, mtllib, comments) carry nothing we use.
  }

  Mesh mesh;
  const Eigen::Index n = static_cast<Eigen::Index>(positions.size() / 3);
  mesh.positions =
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(positions.data(), n, 3);
  mesh.triangles = Eigen::Map<Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(
      triangles.data(), static_cast<Eigen::Index>(triangles.size() / 3), 3);
  if (any_color)
    mesh.colors =
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(colors.data(), n, 3);
  return mesh;
}

std::string write_obj(const Mesh& mesh) {
  std::string out;
  out.reserve(static_cast<size_t>(mesh.vertex_count()) * 64 + mesh.face_count() * 24);
  char buffer[160];
  const bool colored = mesh.colors.rows() == mesh.vertex_count();
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    int len = colored
                  ? std::snprintf(buffer, sizeof buffer, "v %.17g %.17g %.17g %.9g %.9g %.9g\n",
                                  mesh.positions(v, 0), mesh.positions(v, 1), mesh.positions(v, 2),
                                  mesh.colors(v, 0), mesh.colors(v, 1), mesh.colors(v, 2))
                  : std::snprintf(buffer, sizeof buffer, "v %.17g %.17g %.17g\n",
                                  mesh.positions(v, 0), mesh.positions(v, 1), mesh.positions(v, 2));
    out.append(buffer, static_cast<size_t>(len));
  }
  for (int f = 0; f < mesh.face_count(); ++f) {
    int len = std::snprintf(buffer, sizeof buffer, "f %d %d %d\n", mesh.triangles(f, 0) + 1,
                            mesh.triangles(f, 1) + 1, mesh.triangles(f, 2) + 1);
    out.append(buffer, static_cast<size_t>(len));
  }
  return out;
}

}  // namespace lapmesh::io
