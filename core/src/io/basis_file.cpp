#include "lapmesh/io/basis_file.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <iterator>

#include "io/formats_internal.h"
#include "lapmesh/error.h"

namespace lapmesh {
namespace {

static_assert(std::endian::native == std::endian::little,
              "basis files are little-endian; add byte swapping for this platform");

constexpr char kMagic[8] = {'L', 'A', 'P', 'B', 'A', 'S', 'I', 'S'};
constexpr std::uint32_t kVersion = 2;  // 1: float64 only, no precision field
constexpr size_t kHeaderBytes = 48;

// Word-wise FNV-1a: fast enough for gigabyte bases, and any flipped bit changes it.
std::uint64_t checksum(const char* data, size_t size) {
  std::uint64_t hash = 0xcbf29ce484222325ULL;
  for (size_t offset = 0; offset < size; offset += 8) {
    std::uint64_t word;
    std::memcpy(&word, data + offset, 8);
    hash = (hash ^ word) * 0x100000001b3ULL;
    hash ^= hash >> 29;
  }
  return hash;
}

template <typename T>
void put(std::string& out, size_t& offset, T value) {
  std::memcpy(out.data() + offset, &value, sizeof value);
  offset += sizeof value;
}

void put_doubles(std::string& out, size_t& offset, const double* values, size_t count) {
  std::memcpy(out.data() + offset, values, count * sizeof(double));
  offset += count * sizeof(double);
}

template <typename T>
T get(std::string_view bytes, size_t offset) {
  T value;
  std::memcpy(&value, bytes.data() + offset, sizeof value);
  return value;
}

// The header's Laplacian field: 0 graph, 1 cotan, 2 robust.
constexpr LaplacianKind kLaplacianCodes[] = {LaplacianKind::graph, LaplacianKind::cotan,
                                             LaplacianKind::robust};
std::uint32_t laplacian_code(LaplacianKind kind) {
  return static_cast<std::uint32_t>(
      std::find(std::begin(kLaplacianCodes), std::end(kLaplacianCodes), kind) -
      std::begin(kLaplacianCodes));
}

// Bytes of Phi in the file, padded to a multiple of 8.
std::uint64_t vector_bytes(std::uint64_t n, std::uint64_t k, BasisPrecision precision) {
  return precision == BasisPrecision::float64 ? n * k * 8 : (n * k * 4 + 7) / 8 * 8;
}

}  // namespace

std::string write_basis_file(const Eigenbasis& basis, std::uint64_t mesh_hash,
                             BasisPrecision precision) {
  const size_t n = static_cast<size_t>(basis.vertex_count());
  const size_t k = static_cast<size_t>(basis.eigenvalues.size());
  if (static_cast<size_t>(basis.vector_count()) != k || static_cast<size_t>(basis.mass.size()) != n)
    throw ParameterError("basis file: eigenvalues, vectors and mass do not match in size");
  const bool single = precision == BasisPrecision::float32;
  std::string out(kHeaderBytes + (k + n + 1) * 8 + vector_bytes(n, k, precision), '\0');
  size_t offset = 0;
  std::memcpy(out.data(), kMagic, sizeof kMagic);
  offset += sizeof kMagic;
  // A float64 basis stays a version 1 file, byte for byte what earlier versions wrote and read.
  put<std::uint32_t>(out, offset, single ? kVersion : 1);
  put<std::uint32_t>(out, offset, laplacian_code(basis.laplacian));
  put<std::uint32_t>(out, offset, basis.mass_kind == MassKind::voronoi ? 0 : 1);
  put<std::uint32_t>(out, offset, single ? 1 : 0);
  put<std::uint64_t>(out, offset, n);
  put<std::uint64_t>(out, offset, k);
  put<std::uint64_t>(out, offset, mesh_hash);
  put_doubles(out, offset, basis.eigenvalues.data(), k);
  const bool held_single = basis.precision() == BasisPrecision::float32;
  if (single) {
    if (held_single) {
      std::memcpy(out.data() + offset, basis.vectors_float32.data(), n * k * 4);
    } else {
      const double* phi = basis.vectors.data();
      for (size_t i = 0; i < n * k; ++i) put<float>(out, offset, static_cast<float>(phi[i]));
    }
    offset = kHeaderBytes + k * 8 + vector_bytes(n, k, precision);  // past the zero padding
  } else if (held_single) {
    const float* phi = basis.vectors_float32.data();
    for (size_t i = 0; i < n * k; ++i) put<double>(out, offset, phi[i]);
  } else {
    put_doubles(out, offset, basis.vectors.data(), n * k);
  }
  put_doubles(out, offset, basis.mass.data(), n);
  put<std::uint64_t>(out, offset, checksum(out.data(), offset));
  return out;
}

Eigenbasis read_basis_file(std::string_view bytes, std::uint64_t* mesh_hash,
                           BasisPrecision* precision) {
  if (bytes.size() < kHeaderBytes + 8 || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw InputError("not a lapmesh basis file (no LAPBASIS header)");
  const auto version = get<std::uint32_t>(bytes, 8);
  if (version < 1 || version > kVersion)
    throw InputError("basis file version " + std::to_string(version) +
                     " is not supported (this lapmesh reads versions 1 to " +
                     std::to_string(kVersion) + ")");
  const auto laplacian = get<std::uint32_t>(bytes, 12), mass = get<std::uint32_t>(bytes, 16);
  const auto stored = get<std::uint32_t>(bytes, 20);
  const auto n = get<std::uint64_t>(bytes, 24), k = get<std::uint64_t>(bytes, 32);
  if (laplacian >= std::size(kLaplacianCodes) || mass > 1)
    throw InputError("basis file: unknown Laplacian or mass kind");
  if (stored > (version == 1 ? 0u : 1u))
    throw InputError("basis file: unknown precision " + std::to_string(stored));
  const BasisPrecision kind = stored == 1 ? BasisPrecision::float32 : BasisPrecision::float64;
  // Sizes from a damaged header must not overflow the expected length.
  constexpr std::uint64_t kLimit = 1ULL << 40;
  if (n == 0 || k == 0 || n > kLimit || k > kLimit || n * k > kLimit)
    throw InputError("basis file: implausible size n = " + std::to_string(n) +
                     ", k = " + std::to_string(k));
  const std::uint64_t expected = kHeaderBytes + (k + n + 1) * 8 + vector_bytes(n, k, kind);
  if (bytes.size() != expected)
    throw InputError("basis file is " + std::to_string(bytes.size()) + " bytes, expected " +
                     std::to_string(expected) + " for n = " + std::to_string(n) + ", k = " +
                     std::to_string(k) + (bytes.size() < expected ? " (truncated)" : ""));
  const size_t body = bytes.size() - 8;
  if (checksum(bytes.data(), body) != get<std::uint64_t>(bytes, body))
    throw InputError("basis file checksum mismatch: the file is corrupted");

  Eigenbasis basis;
  basis.laplacian = kLaplacianCodes[laplacian];
  basis.mass_kind = mass == 0 ? MassKind::voronoi : MassKind::barycentric;
  basis.eigenvalues.resize(static_cast<Eigen::Index>(k));
  basis.mass.resize(static_cast<Eigen::Index>(n));
  size_t offset = kHeaderBytes;
  std::memcpy(basis.eigenvalues.data(), bytes.data() + offset, k * 8);
  offset += k * 8;
  if (kind == BasisPrecision::float32) {
    basis.vectors_float32.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(k));
    std::memcpy(basis.vectors_float32.data(), bytes.data() + offset, n * k * 4);
  } else {
    basis.vectors.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(k));
    std::memcpy(basis.vectors.data(), bytes.data() + offset, n * k * 8);
  }
  offset += vector_bytes(n, k, kind);
  std::memcpy(basis.mass.data(), bytes.data() + offset, n * 8);
  if (mesh_hash) *mesh_hash = get<std::uint64_t>(bytes, 40);
  if (precision) *precision = kind;
  return basis;
}

Eigenbasis read_basis_path(const std::string& path, std::uint64_t* mesh_hash,
                           BasisPrecision* precision) {
  const io::FileBuffer file = io::read_file_buffer(path);
  return read_basis_file(file.bytes(), mesh_hash, precision);
}

}  // namespace lapmesh
