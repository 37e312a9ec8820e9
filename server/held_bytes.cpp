// What the service's cached objects hold in memory, charged to the cache's budget.
#include "server/held_bytes.h"

#include "lapmesh/io/layout.h"

namespace lapmesh::server {
namespace {

// What a mesh's kept input layout holds in memory (lapmesh/io/layout.h).
std::size_t layout_bytes(const SourceLayout* layout) {
  if (!layout) return 0;
  return layout->glb.size() + sizeof(double) * layout->texcoords.size() +
         sizeof(int) * (layout->corners.size() + layout->corner_texcoords.size());
}

}  // namespace

std::size_t mesh_bytes(const Mesh& mesh) {
  return sizeof(double) * 3 * (mesh.positions.rows() + mesh.colors.rows() + mesh.normals.rows()) +
         sizeof(int) * (3 * mesh.triangles.rows() + mesh.input_vertex_ids.rows()) +
         layout_bytes(mesh.layout.get());
}

std::size_t basis_bytes(const Eigenbasis& basis) {
  return sizeof(double) * (basis.vectors.size() + basis.eigenvalues.size() + basis.mass.size()) +
         sizeof(float) * basis.vectors_float32.size();
}

std::size_t sparse_bytes(const Eigen::SparseMatrix<double>& matrix) {
  return (sizeof(double) + sizeof(int)) * matrix.nonZeros() +
         sizeof(int) * (matrix.outerSize() + 1);
}

std::size_t string_heap_bytes(const std::string& text) {
  return text.capacity() > std::string().capacity() ? allocation_bytes(text.capacity() + 1) : 0;
}

std::string capped_utf8(std::string text, std::size_t limit) {
  if (text.size() <= limit) return text;
  const std::string ellipsis = "\u2026";
  std::size_t end = limit - ellipsis.size();
  while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xc0) == 0x80) --end;
  text.resize(end);
  text += ellipsis;
  text.shrink_to_fit();
  return text;
}

}  // namespace lapmesh::server
