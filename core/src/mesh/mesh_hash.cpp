#include "lapmesh/mesh_hash.h"

#include <cstring>

namespace lapmesh {
namespace {

class Fnv1a {
 public:
  void add(const void* data, size_t size) {
    const auto* bytes = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < size; ++i) hash_ = (hash_ ^ bytes[i]) * 0x100000001b3ULL;
  }
  void add_u64(std::uint64_t value) {
    unsigned char bytes[8];
    for (int i = 0; i < 8; ++i) bytes[i] = static_cast<unsigned char>(value >> (8 * i));
    add(bytes, 8);
  }
  std::uint64_t value() const { return hash_; }

 private:
  std::uint64_t hash_ = 0xcbf29ce484222325ULL;
};

}  // namespace

std::uint64_t mesh_content_hash(const Mesh& mesh) {
  Fnv1a hash;
  hash.add_u64(static_cast<std::uint64_t>(mesh.vertex_count()));
  hash.add_u64(static_cast<std::uint64_t>(mesh.face_count()));
  for (Eigen::Index v = 0; v < mesh.positions.rows(); ++v)
    for (int c = 0; c < 3; ++c) {
      std::uint64_t bits;
      const double x = mesh.positions(v, c);
      std::memcpy(&bits, &x, sizeof bits);
      hash.add_u64(bits);
    }
  for (Eigen::Index f = 0; f < mesh.triangles.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const auto id = static_cast<std::uint32_t>(mesh.triangles(f, c));
      const unsigned char bytes[4] = {
          static_cast<unsigned char>(id), static_cast<unsigned char>(id >> 8),
          static_cast<unsigned char>(id >> 16), static_cast<unsigned char>(id >> 24)};
      hash.add(bytes, 4);
    }
  return hash.value();
}

}  // namespace lapmesh
