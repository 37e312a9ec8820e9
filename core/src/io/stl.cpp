// STL, ASCII and binary. STL stores each triangle's corners separately: they are read as separate
// vertices, and cleaning's welding (clean.h) gives the mesh its connectivity.
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "io/formats_internal.h"
#include "io/text_tokens.h"
#include "lapmesh/error.h"

namespace lapmesh::io {
namespace {

// Each corner is a vertex of its own here; cleaning welds them (clean.h), as for every format.
class Corners {
 public:
  explicit Corners(size_t expected_faces = 0) { positions_.reserve(expected_faces * 9); }

  int add(double x, double y, double z) {
    positions_.insert(positions_.end(), {x, y, z});
    return static_cast<int>(positions_.size() / 3) - 1;
  }

  Mesh finish(std::vector<int>& triangles) {
    Mesh mesh;
    mesh.positions = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(
        positions_.data(), static_cast<Eigen::Index>(positions_.size() / 3), 3);
    mesh.triangles = Eigen::Map<Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(
        triangles.data(), static_cast<Eigen::Index>(triangles.size() / 3), 3);
    return mesh;
  }

 private:
  std::vector<double> positions_;
};

bool is_binary_stl(std::string_view bytes) {
  if (bytes.size() < 84) return false;
  uint32_t count;
  std::memcpy(&count, bytes.data() + 80, 4);
  return bytes.size() == 84 + 50 * static_cast<uint64_t>(count);
}

Mesh read_binary_stl(std::string_view bytes) {
  uint32_t count;
  std::memcpy(&count, bytes.data() + 80, 4);
  Corners corners(count);
  std::vector<int> triangles;
  triangles.reserve(static_cast<size_t>(count) * 3);
  for (uint32_t f = 0; f < count; ++f) {
    const char* facet = bytes.data() + 84 + 50 * static_cast<size_t>(f);
    for (int corner = 0; corner < 3; ++corner) {
      float xyz[3];
      std::memcpy(xyz, facet + 12 + 12 * corner, 12);  // after the facet normal
      triangles.push_back(corners.add(xyz[0], xyz[1], xyz[2]));
    }
  }
  return corners.finish(triangles);
}

Mesh read_ascii_stl(std::string_view bytes) {
  TextTokens tokens(bytes, "STL");
  Corners corners;
  std::vector<int> triangles, polygon;
  tokens.expect("solid");
  tokens.skip_line();  // the solid's name
  while (!tokens.at_end()) {
    const std::string_view keyword = tokens.next();
    if (keyword == "endsolid") {
      tokens.skip_line();
      if (tokens.at_end()) break;
      tokens.expect("solid");  // files may hold several solids
      tokens.skip_line();
      continue;
    }
    if (keyword != "facet")
      tokens.fail("expected 'facet' or 'endsolid', found '" + std::string(keyword.substr(0, 40)) +
                  "'");
    tokens.expect("normal");
    for (int k = 0; k < 3; ++k) tokens.number("a facet normal");
    tokens.expect("outer");
    tokens.expect("loop");
    polygon.clear();
    for (std::string_view word = tokens.next(); word != "endloop"; word = tokens.next()) {
      if (word != "vertex")
        tokens.fail("expected 'vertex' or 'endloop', found '" + std::string(word.substr(0, 40)) +
                    "'");
      const double x = tokens.number("x"), y = tokens.number("y"), z = tokens.number("z");
      polygon.push_back(corners.add(x, y, z));
    }
    if (polygon.size() < 3)
      tokens.fail("a facet needs at least 3 vertices, found " + std::to_string(polygon.size()));
    for (size_t k = 1; k + 1 < polygon.size(); ++k)
      triangles.insert(triangles.end(), {polygon[0], polygon[k], polygon[k + 1]});
    tokens.expect("endfacet");
  }
  return corners.finish(triangles);
}

}  // namespace

Mesh read_stl(std::string_view bytes) {
  // Some binary files also start with "solid": the exact binary size decides first.
  if (is_binary_stl(bytes)) return read_binary_stl(bytes);
  if (bytes.substr(0, 5) == "solid" && bytes.find("facet") != std::string_view::npos)
    return read_ascii_stl(bytes);
  if (bytes.size() < 84)
    throw InputError("STL: file truncated: " + std::to_string(bytes.size()) +
                     " bytes is shorter than the 84-byte binary header");
  uint32_t count;
  std::memcpy(&count, bytes.data() + 80, 4);
  throw InputError("STL: file truncated or corrupt: the binary header claims " +
                   std::to_string(count) + " triangles (" +
                   std::to_string(84 + 50 * static_cast<uint64_t>(count)) +
                   " bytes) but the file has " + std::to_string(bytes.size()) + " bytes");
}

std::string write_stl(const Mesh& mesh) {
  std::string out(80, '\0');
  std::memcpy(out.data(), "binary STL written by lapmesh", 29);
  const uint32_t count = static_cast<uint32_t>(mesh.face_count());
  out.append(reinterpret_cast<const char*>(&count), 4);
  out.reserve(84 + 50 * static_cast<size_t>(count));
  for (int f = 0; f < mesh.face_count(); ++f) {
    const Eigen::Vector3d a = mesh.positions.row(mesh.triangles(f, 0));
    const Eigen::Vector3d b = mesh.positions.row(mesh.triangles(f, 1));
    const Eigen::Vector3d c = mesh.positions.row(mesh.triangles(f, 2));
    const Eigen::Vector3d normal = (b - a).cross(c - a).stableNormalized();
    float values[12];
    for (int k = 0; k < 3; ++k) {
      values[k] = static_cast<float>(normal[k]);
      values[3 + k] = static_cast<float>(a[k]);
      values[6 + k] = static_cast<float>(b[k]);
      values[9 + k] = static_cast<float>(c[k]);
    }
    out.append(reinterpret_cast<const char*>(values), sizeof values);
    out.append(2, '\0');
  }
  return out;
}

}  // namespace lapmesh::io
