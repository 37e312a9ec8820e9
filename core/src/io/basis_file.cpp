#include "lapmesh/io/basis_file.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <iterator>

#include "lapmesh/error.h"

namespace lapmesh {
namespace {

static_assert(std::endian::native == std::endian::little,
              "basis files are little-endian; add byte swapping for this platform");

constexpr char kMagic[8] = {'L', 'A', 'P', 'B', 'A', 'S', 'I', 'S'};
constexpr std::uint32_t kVersion = 1;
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

}  // namespace

std::string write_basis_file(const Eigenbasis& basis, std::uint64_t mesh_hash) {
  const size_t n = static_cast<size_t>(basis.vectors.rows());
  const size_t k = static_cast<size_t>(basis.eigenvalues.size());
  if (static_cast<size_t>(basis.vectors.cols()) != k || static_cast<size_t>(basis.mass.size()) != n)
    throw ParameterError("basis file: eigenvalues, vectors and mass do not match in size");
  std::string out(kHeaderBytes + (k + n * k + n + 1) * 8, '\0');
  size_t offset = 0;
  std::memcpy(out.data(), kMagic, sizeof kMagic);
  offset += sizeof kMagic;
  put<std::uint32_t>(out, offset, kVersion);
  put<std::uint32_t>(out, offset, laplacian_code(basis.laplacian));
  put<std::uint32_t>(out, offset, basis.mass_kind == MassKind::voronoi ? 0 : 1);
  put<std::uint32_t>(out, offset, 0);
  put<std::uint64_t>(out, offset, n);
  put<std::uint64_t>(out, offset, k);
  put<std::uint64_t>(out, offset, mesh_hash);
  put_doubles(out, offset, basis.eigenvalues.data(), k);
  put_doubles(out, offset, basis.vectors.data(), n * k);
  put_doubles(out, offset, basis.mass.data(), n);
  put<std::uint64_t>(out, offset, checksum(out.data(), offset));
  return out;
}

Eigenbasis read_basis_file(std::string_view bytes, std::uint64_t* mesh_hash) {
  if (bytes.size() < kHeaderBytes + 8 || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw InputError("not a lapmesh basis file (no LAPBASIS header)");
  const auto version = get<std::uint32_t>(bytes, 8);
  if (version != kVersion)
    throw InputError("basis file version " + std::to_string(version) +
                     " is not supported (this lapmesh reads version " + std::to_string(kVersion) +
                     ")");
  const auto laplacian = get<std::uint32_t>(bytes, 12), mass = get<std::uint32_t>(bytes, 16);
  const auto n = get<std::uint64_t>(bytes, 24), k = get<std::uint64_t>(bytes, 32);
  if (laplacian >= std::size(kLaplacianCodes) || mass > 1)
    throw InputError("basis file: unknown Laplacian or mass kind");
  // Sizes from a damaged header must not overflow the expected length.
  constexpr std::uint64_t kLimit = 1ULL << 40;
  if (n == 0 || k == 0 || n > kLimit || k > kLimit || n * k > kLimit)
    throw InputError("basis file: implausible size n = " + std::to_string(n) +
                     ", k = " + std::to_string(k));
  const std::uint64_t expected = kHeaderBytes + (k + n * k + n + 1) * 8;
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
  basis.vectors.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(k));
  basis.mass.resize(static_cast<Eigen::Index>(n));
  size_t offset = kHeaderBytes;
  std::memcpy(basis.eigenvalues.data(), bytes.data() + offset, k * 8);
  offset += k * 8;
  std::memcpy(basis.vectors.data(), bytes.data() + offset, n * k * 8);
  offset += n * k * 8;
  std::memcpy(basis.mass.data(), bytes.data() + offset, n * 8);
  if (mesh_hash) *mesh_hash = get<std::uint64_t>(bytes, 40);
  return basis;
}

}  // namespace lapmesh
