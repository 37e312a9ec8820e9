#pragma once
// Binary files of a computed eigenbasis, so a server can persist and reload it.
//
// Layout (all little-endian):
//   offset 0   8 bytes  magic "LAPBASIS"
//          8   u32      version: 1 (float64 only), or 2 (the precision field below)
//         12   u32      Laplacian kind (0 graph, 1 cotan, 2 robust)
//         16   u32      mass kind (0 voronoi, 1 barycentric)
//         20   u32      version 1: 0; version 2: Phi's precision (0 float64, 1 float32)
//         24   u64      n (vertices)
//         32   u64      k (eigenpairs)
//         40   u64      mesh content hash (mesh_hash.h)
//         48   k   f64  eigenvalues, ascending
//              n*k f64  Phi, column by column (eigenvector after eigenvector); float32: n*k
//                       f32 (each the double rounded to nearest), then 4 zero bytes if n*k is odd
//              n   f64  the mass diagonal
//         end  u64      checksum of every byte before it: FNV-1a 64 over little-endian
//                       64-bit words (the layout keeps the length a multiple of 8)
#include <cstdint>
#include <string>
#include <string_view>

#include "lapmesh/spectrum.h"

namespace lapmesh {

// How Phi is stored in a basis file (BasisPrecision, lapmesh/spectrum.h): float64 bit-exact (a
// version 1 file, which readers before version 2 also read), or float32, half the bytes.

// Serialises the basis with the hash of the mesh it belongs to; eigenvalues and mass are always
// bit-exact doubles, Phi at `precision` (from a basis held at either precision).
std::string write_basis_file(const Eigenbasis& basis, std::uint64_t mesh_hash,
                             BasisPrecision precision = BasisPrecision::float64);

// Parses a basis file of version 1 or 2 (a float32 Phi is held as float32: vectors_float32, so
// with_precision to widen it); stores the mesh
// hash in *mesh_hash and Phi's stored precision in *precision when given. Throws InputError on
// a wrong magic or version, a truncated or oversized file, unknown kinds or precision, or a
// checksum mismatch.
Eigenbasis read_basis_file(std::string_view bytes, std::uint64_t* mesh_hash = nullptr,
                           BasisPrecision* precision = nullptr);

// read_basis_file on the contents of the file at `path`, read as read_mesh_file reads a mesh
// (into memory that is not cleared first, on huge pages: a basis file is large); a missing or
// unreadable file is an InputError too.
Eigenbasis read_basis_path(const std::string& path, std::uint64_t* mesh_hash = nullptr,
                           BasisPrecision* precision = nullptr);

}  // namespace lapmesh
