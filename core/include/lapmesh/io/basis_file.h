#pragma once
// Binary files of a computed eigenbasis, so a server can persist and reload it.
//
// Layout (all little-endian):
//   offset 0   8 bytes  magic "LAPBASIS"
//          8   u32      version (1)
//         12   u32      Laplacian kind (0 graph, 1 cotan, 2 robust)
//         16   u32      mass kind (0 voronoi, 1 barycentric)
//         20   u32      reserved, 0
//         24   u64      n (vertices)
//         32   u64      k (eigenpairs)
//         40   u64      mesh content hash (mesh_hash.h)
//         48   k   f64  eigenvalues, ascending
//              n*k f64  Phi, column by column (eigenvector after eigenvector)
//              n   f64  the mass diagonal
//         end  u64      checksum of every byte before it: FNV-1a 64 over little-endian
//                       64-bit words (the layout keeps the length a multiple of 8)
#include <cstdint>
#include <string>
#include <string_view>

#include "lapmesh/spectrum.h"

namespace lapmesh {

// Serialises the basis (bit-exact doubles) with the hash of the mesh it belongs to.
std::string write_basis_file(const Eigenbasis& basis, std::uint64_t mesh_hash);

// Parses a basis file; stores the mesh hash in *mesh_hash when given. Throws InputError on a
// wrong magic or version, a truncated or oversized file, unknown kinds, or a checksum mismatch.
Eigenbasis read_basis_file(std::string_view bytes, std::uint64_t* mesh_hash = nullptr);

}  // namespace lapmesh
