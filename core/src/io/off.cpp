// Geomview OFF (with the C and N variants): text, counts first, then vertices and polygons.
#include <cstdio>
#include <string>
#include <vector>

#include "io/formats_internal.h"
#include "io/text_tokens.h"
#include "lapmesh/error.h"

namespace lapmesh::io {

namespace {

struct OffHeader {
  bool has_normals = false;
  bool has_colors = false;
  long long vertex_count = 0;
  long long face_count = 0;
};

OffHeader read_header(TextTokens& tokens) {
  const std::string_view keyword = tokens.next();
  if (keyword.size() < 3 || keyword.substr(keyword.size() - 3) != "OFF")
    tokens.fail("expected the OFF keyword, found '" + std::string(keyword.substr(0, 40)) + "'");
  const std::string_view variant = keyword.substr(0, keyword.size() - 3);
  if (variant != "" && variant != "C" && variant != "N" && variant != "NC" && variant != "CN")
    tokens.fail("the OFF variant '" + std::string(keyword) +
                "' is not supported (OFF, COFF, NOFF, CNOFF)");
  OffHeader header;
  header.has_normals = variant.find('N') != std::string_view::npos;
  header.has_colors = variant.find('C') != std::string_view::npos;
  header.vertex_count = tokens.integer("the vertex count");
  header.face_count = tokens.integer("the face count");
  tokens.integer("the edge count");
  if (header.vertex_count < 0 || header.face_count < 0)
    tokens.fail("negative vertex or face count");
  return header;
}

}  // namespace

std::uint64_t off_declared_faces(std::string_view bytes) {
  TextTokens tokens(bytes, "OFF", '#');
  return static_cast<std::uint64_t>(read_header(tokens).face_count);
}

Mesh read_off(std::string_view bytes) {
  TextTokens tokens(bytes, "OFF", '#');
  const auto [has_normals, has_colors, vertex_count, face_count] = read_header(tokens);
  // Nothing is allocated from the header's counts: storage grows with the data actually read,
  // so a header claiming billions of vertices fails at the end of the bytes, not in malloc.
  std::vector<double> positions, normals, colors;
  for (long long v = 0; v < vertex_count; ++v) {
    if (tokens.at_end())
      throw InputError("OFF: file truncated: expected " + std::to_string(vertex_count) +
                       " vertices, got " + std::to_string(v));
    for (int k = 0; k < 3; ++k) positions.push_back(tokens.number("a vertex coordinate"));
    if (has_normals)
      for (int k = 0; k < 3; ++k) normals.push_back(tokens.number("a vertex normal"));
    if (has_colors)
      for (int k = 0; k < 3; ++k) colors.push_back(tokens.number("a vertex colour"));
    tokens.skip_line();  // alpha, texture coordinates
  }
  using RowMajor3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
  Mesh mesh;
  mesh.positions = Eigen::Map<RowMajor3d>(positions.data(), vertex_count, 3);
  if (has_normals) mesh.normals = Eigen::Map<RowMajor3d>(normals.data(), vertex_count, 3);
  if (has_colors) mesh.colors = Eigen::Map<RowMajor3d>(colors.data(), vertex_count, 3);
  // COFF colours are either in [0, 1] or integers in [0, 255].
  if (has_colors && vertex_count > 0 && mesh.colors.maxCoeff() > 1.0) mesh.colors /= 255.0;

  std::vector<int> triangles;
  std::vector<int> polygon;
  for (long long f = 0; f < face_count; ++f) {
    if (tokens.at_end())
      throw InputError("OFF: file truncated: expected " + std::to_string(face_count) +
                       " faces, got " + std::to_string(f));
    const long long corners = tokens.integer("a face's vertex count");
    if (corners < 3)
      tokens.fail("a face needs at least 3 vertices, found " + std::to_string(corners));
    if (corners > static_cast<long long>(tokens.remaining_bytes()))
      tokens.fail("a face claims " + std::to_string(corners) + " vertices: file truncated?");
    polygon.clear();
    for (long long k = 0; k < corners; ++k) {
      const long long index = tokens.integer("a face's vertex index");
      if (index < 0 || index >= vertex_count)
        tokens.fail("face index " + std::to_string(index) + " out of range (" +
                    std::to_string(vertex_count) + " vertices)");
      polygon.push_back(static_cast<int>(index));
    }
    tokens.skip_line();  // face colour
    for (size_t k = 1; k + 1 < polygon.size(); ++k)
      triangles.insert(triangles.end(), {polygon[0], polygon[k], polygon[k + 1]});
  }
  mesh.triangles = Eigen::Map<Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(
      triangles.data(), static_cast<Eigen::Index>(triangles.size() / 3), 3);
  return mesh;
}

std::string write_off(const Mesh& mesh) {
  const bool colored = mesh.colors.rows() == mesh.vertex_count();
  std::string out = colored ? "COFF\n" : "OFF\n";
  out += std::to_string(mesh.vertex_count()) + " " + std::to_string(mesh.face_count()) + " 0\n";
  out.reserve(out.size() + static_cast<size_t>(mesh.vertex_count()) * 64 + mesh.face_count() * 24);
  char buffer[200];
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    const int length =
        colored ? std::snprintf(buffer, sizeof buffer, "%.17g %.17g %.17g %.9g %.9g %.9g 1\n",
                                mesh.positions(v, 0), mesh.positions(v, 1), mesh.positions(v, 2),
                                mesh.colors(v, 0), mesh.colors(v, 1), mesh.colors(v, 2))
                : std::snprintf(buffer, sizeof buffer, "%.17g %.17g %.17g\n", mesh.positions(v, 0),
                                mesh.positions(v, 1), mesh.positions(v, 2));
    out.append(buffer, static_cast<size_t>(length));
  }
  for (int f = 0; f < mesh.face_count(); ++f) {
    const int length = std::snprintf(buffer, sizeof buffer, "3 %d %d %d\n", mesh.triangles(f, 0),
                                     mesh.triangles(f, 1), mesh.triangles(f, 2));
    out.append(buffer, static_cast<size_t>(length));
  }
  return out;
}

}  // namespace lapmesh::io
