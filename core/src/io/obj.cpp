#include <charconv>
#include <cstdio>
#include <string>
#include <vector>

#include "io/formats_internal.h"
#include "lapmesh/error.h"
#include "lapmesh/io/layout.h"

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
  std::vector<double> positions, colors, texcoords;
  std::vector<int> triangles, corner_texcoords;
  std::vector<long> polygon, polygon_texcoords;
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
    } else if (keyword == "vt") {
      texcoords.push_back(cursor.next_double("u"));
      const std::string_view v = cursor.next_token();
      double value = 0.0;
      if (!v.empty()) {
        auto [stop, ec] = std::from_chars(v.data(), v.data() + v.size(), value);
        if (ec != std::errc() || stop != v.data() + v.size())
          cursor.fail("expected a number for v, found '" + std::string(v) + "'");
      }
      texcoords.push_back(value);
    } else if (keyword == "f") {
      polygon.clear();
      polygon_texcoords.clear();
      const long vertex_count = static_cast<long>(positions.size() / 3);
      const long texcoord_count = static_cast<long>(texcoords.size() / 2);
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
        // v/vt, v/vt/vn: the vt index, resolved like the vertex index; -1 when absent.
        long texcoord = -1;
        const size_t slash = token.find('/');
        if (slash != std::string_view::npos) {
          std::string_view vt = token.substr(slash + 1);
          vt = vt.substr(0, vt.find('/'));
          if (!vt.empty()) {
            long value = 0;
            auto [vt_stop, vt_ec] = std::from_chars(vt.data(), vt.data() + vt.size(), value);
            texcoord = value > 0 ? value - 1 : texcoord_count + value;
            if (vt_ec != std::errc() || vt_stop != vt.data() + vt.size() || value == 0 ||
                texcoord < 0 || texcoord >= texcoord_count)
              cursor.fail("texture coordinate index '" + std::string(vt) + "' out of range (" +
                          std::to_string(texcoord_count) + " vt lines)");
          }
        }
        polygon_texcoords.push_back(texcoord);
      }
      if (polygon.size() < 3)
        cursor.fail("a face needs at least 3 vertices, found " + std::to_string(polygon.size()));
      for (size_t k = 1; k + 1 < polygon.size(); ++k)
        triangles.insert(triangles.end(),
                         {static_cast<int>(polygon[0]), static_cast<int>(polygon[k]),
                          static_cast<int>(polygon[k + 1])});
      for (size_t k = 1; k + 1 < polygon.size(); ++k)
        corner_texcoords.insert(
            corner_texcoords.end(),
            {static_cast<int>(polygon_texcoords[0]), static_cast<int>(polygon_texcoords[k]),
             static_cast<int>(polygon_texcoords[k + 1])});
    }
    // Other statements (vn, g, o, s, usemtl, mtllib, comments) carry nothing we use: normals
    // of results are recomputed by whoever draws them.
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
  if (!texcoords.empty()) {
    auto layout = std::make_shared<SourceLayout>();
    layout->vertex_count = mesh.vertex_count();
    layout->texcoords = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>(
        texcoords.data(), static_cast<Eigen::Index>(texcoords.size() / 2), 2);
    layout->corners = mesh.triangles;
    layout->corner_texcoords = Eigen::Map<Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(
        corner_texcoords.data(), mesh.face_count(), 3);
    mesh.layout = std::move(layout);
  }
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
  // An OBJ layout as read; a glTF layout's TEXCOORD_0 as vt (gltf_layout_as_obj).
  Eigen::VectorXi ids = mesh.layout ? layout_vertex_ids(mesh) : Eigen::VectorXi();
  SourceLayout from_gltf;
  const SourceLayout* layout = mesh.layout.get();
  if (ids.size() > 0 && !layout->glb.empty()) layout = &(from_gltf = gltf_layout_as_obj(*layout));
  if (ids.size() > 0 && layout->texcoords.rows() == 0) ids.resize(0);
  if (ids.size() == 0) {
    for (int f = 0; f < mesh.face_count(); ++f) {
      int len = std::snprintf(buffer, sizeof buffer, "f %d %d %d\n", mesh.triangles(f, 0) + 1,
                              mesh.triangles(f, 1) + 1, mesh.triangles(f, 2) + 1);
      out.append(buffer, static_cast<size_t>(len));
    }
    return out;
  }
  // The input's vt and its faces' corners, on the mesh's vertices: a face that welding or
  // cleaning collapsed is left out, as the mesh leaves it out.
  for (Eigen::Index t = 0; t < layout->texcoords.rows(); ++t) {
    int len = std::snprintf(buffer, sizeof buffer, "vt %.17g %.17g\n", layout->texcoords(t, 0),
                            layout->texcoords(t, 1));
    out.append(buffer, static_cast<size_t>(len));
  }
  for (Eigen::Index f = 0; f < layout->corners.rows(); ++f) {
    int v[3];
    for (int k = 0; k < 3; ++k) v[k] = ids[layout->corners(f, k)];
    if (v[0] < 0 || v[1] < 0 || v[2] < 0 || v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) continue;
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      const int t = layout->corner_texcoords(f, k);
      int len = t >= 0 ? std::snprintf(buffer, sizeof buffer, " %d/%d", v[k] + 1, t + 1)
                       : std::snprintf(buffer, sizeof buffer, " %d", v[k] + 1);
      out.append(buffer, static_cast<size_t>(len));
    }
    out += '\n';
  }
  return out;
}

}  // namespace lapmesh::io
