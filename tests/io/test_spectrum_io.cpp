#include <cmath>
#include <cstring>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "lapmesh/clean.h"
#include "lapmesh/error.h"
#include "lapmesh/filters.h"
#include "lapmesh/io/basis_file.h"
#include "lapmesh/mesh_hash.h"
#include "lapmesh/primitives.h"
#include "lapmesh/spectrum.h"
#include "support.h"

namespace lapmesh {
namespace {

Eigenbasis small_basis() {
  SpectrumOptions options;
  options.k = 12;
  return compute_eigenbasis(icosphere(2), LaplacianKind::cotan, MassKind::barycentric, options);
}

bool bit_equal(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

TEST(BasisFile, RoundTripIsBitExact) {
  const Eigenbasis basis = small_basis();
  const std::uint64_t hash = mesh_content_hash(icosphere(2));
  std::uint64_t read_hash = 0;
  const Eigenbasis back = read_basis_file(write_basis_file(basis, hash), &read_hash);
  EXPECT_EQ(read_hash, hash);
  EXPECT_EQ(back.laplacian, LaplacianKind::cotan);
  EXPECT_EQ(back.mass_kind, MassKind::barycentric);
  EXPECT_TRUE(bit_equal(back.eigenvalues, basis.eigenvalues));
  EXPECT_TRUE(bit_equal(back.vectors, basis.vectors));
  EXPECT_TRUE(bit_equal(back.mass, basis.mass));
}

// A basis file read from its path (into a huge-page buffer, several huge pages and a partial
// one here) is the basis written, bit for bit; a missing file is an InputError naming it.
TEST(BasisFile, ReadFromAPathIsTheBasisWritten) {
  Eigenbasis basis;
  const int n = 70001, k = 9;  // 5.0 MB of Phi
  basis.eigenvalues = Eigen::VectorXd::LinSpaced(k, 0.0, 8.0);
  basis.vectors = Eigen::MatrixXd::Random(n, k);
  basis.mass = Eigen::VectorXd::Random(n).cwiseAbs();
  const test::TempDir dir;
  {
    std::ofstream out(dir / "basis.bin", std::ios::binary);
    const std::string bytes = write_basis_file(basis, 99);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  std::uint64_t hash = 0;
  const Eigenbasis back = read_basis_path(dir / "basis.bin", &hash);
  EXPECT_EQ(hash, 99u);
  EXPECT_TRUE(bit_equal(back.eigenvalues, basis.eigenvalues));
  EXPECT_TRUE(bit_equal(back.vectors, basis.vectors));
  EXPECT_TRUE(bit_equal(back.mass, basis.mass));
  try {
    read_basis_path(dir / "missing.bin");
    FAIL() << "a missing file was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.bin"), std::string::npos) << e.what();
  }
}

TEST(BasisFile, CorruptionIsRejectedByTheChecksum) {
  const std::string bytes = write_basis_file(small_basis(), 42);
  for (const size_t offset : {size_t{60}, bytes.size() / 2, bytes.size() - 9}) {
    std::string damaged = bytes;
    damaged[offset] = static_cast<char>(damaged[offset] ^ 0x10);
    try {
      read_basis_file(damaged);
      FAIL() << "flipped bit at " << offset << " not detected";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
    }
  }
}

TEST(BasisFile, Float32IsHalfTheBytesWithinItsStatedErrorAndFloat64StaysVersion1) {
  // 829 vertices x 31 pairs: an odd count of floats, so the padding is exercised.
  const Mesh mesh = clean_mesh(read_mesh_file(test::test_mesh("spot_low_resolution.obj")));
  SpectrumOptions options;
  options.k = 31;
  const Eigenbasis basis =
      compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi, options);
  const size_t n = static_cast<size_t>(basis.vertex_count()), k = basis.size();
  ASSERT_EQ(n * k % 2, 1u);
  const std::string wide = write_basis_file(basis, 7);
  const std::string narrow = write_basis_file(basis, 7, BasisPrecision::float32);
  EXPECT_EQ(wide[8], 1);  // what lapmesh wrote and read before float32 existed
  EXPECT_EQ(narrow[8], 2);
  EXPECT_EQ(wide.size() - narrow.size(), n * k * 4 - 4);  // 4 bytes of padding
  BasisPrecision precision = BasisPrecision::float64;
  std::uint64_t hash = 0;
  const Eigenbasis held = read_basis_file(narrow, &hash, &precision);
  EXPECT_EQ(precision, BasisPrecision::float32);
  EXPECT_EQ(held.precision(), BasisPrecision::float32);  // held as stored: half the memory
  EXPECT_EQ(held.vectors.size(), 0);
  // Widening is exact, and writing the float32 basis again gives the same bytes.
  const Eigenbasis back = with_precision(held, BasisPrecision::float64);
  EXPECT_EQ(write_basis_file(held, 7, BasisPrecision::float32), narrow);
  EXPECT_EQ(write_basis_file(held, 7), write_basis_file(back, 7));
  EXPECT_EQ(hash, 7u);
  EXPECT_TRUE(bit_equal(back.eigenvalues, basis.eigenvalues));
  EXPECT_TRUE(bit_equal(back.mass, basis.mass));
  EXPECT_FALSE(bit_equal(back.vectors, basis.vectors));
  // Each eigenvector within 2^-24 relative (rounding to nearest), as docs/eigenbasis.md states.
  for (Eigen::Index j = 0; j < basis.vectors.cols(); ++j)
    EXPECT_LE((back.vectors.col(j) - basis.vectors.col(j)).norm(),
              std::ldexp(1.0, -24) * basis.vectors.col(j).norm())
        << j;
  // A low-pass of the positions through either basis, accumulated in float64, differs by less
  // than 1e-6 of the bounding box's diagonal.
  const double diagonal =
      (mesh.positions.colwise().maxCoeff() - mesh.positions.colwise().minCoeff()).norm();
  const Eigen::MatrixX3d exact =
      lowpass_filter(basis, spectral_coefficients(basis, mesh.positions), 20);
  const Eigen::MatrixX3d rounded =
      lowpass_filter(back, spectral_coefficients(back, mesh.positions), 20);
  EXPECT_LT((rounded - exact).cwiseAbs().maxCoeff(), 1e-6 * diagonal);
  EXPECT_GT((rounded - exact).cwiseAbs().maxCoeff(), 0.0);
  // Filtering the float32 basis as held computes what its widened copy does, bit for bit.
  EXPECT_TRUE(lowpass_filter(held, spectral_coefficients(held, mesh.positions), 20) == rounded);
  std::string unknown = narrow;
  unknown[20] = 2;  // no such precision
  EXPECT_THROW(read_basis_file(unknown), InputError);
}

TEST(BasisFile, TruncatedOrForeignBytesAreInputErrors) {
  const std::string bytes = write_basis_file(small_basis(), 42);
  EXPECT_THROW(read_basis_file(bytes.substr(0, bytes.size() - 8)), InputError);
  EXPECT_THROW(read_basis_file(bytes.substr(0, 20)), InputError);
  EXPECT_THROW(read_basis_file(bytes + "x"), InputError);
  EXPECT_THROW(read_basis_file("v 0 0 0\nf 1 2 3\n"), InputError);
  std::string future = bytes;
  future[8] = 3;  // version 3
  EXPECT_THROW(read_basis_file(future), InputError);
  std::string huge = bytes;
  std::memset(huge.data() + 24, 0xff, 8);  // n = 2^64 - 1 must not overflow the size check
  EXPECT_THROW(read_basis_file(huge), InputError);
}

TEST(MeshHash, DependsOnGeometryAndConnectivityOnly) {
  const Mesh a = icosphere(2);
  Mesh moved = a;
  moved.positions(5, 1) = std::nextafter(moved.positions(5, 1), 2.0);
  Mesh flipped = a;
  std::swap(flipped.triangles(3, 1), flipped.triangles(3, 2));
  Mesh coloured = a;
  coloured.colors = Eigen::MatrixX3d::Ones(a.vertex_count(), 3);
  EXPECT_EQ(mesh_content_hash(a), mesh_content_hash(icosphere(2)));
  EXPECT_NE(mesh_content_hash(a), mesh_content_hash(moved));
  EXPECT_NE(mesh_content_hash(a), mesh_content_hash(flipped));
  EXPECT_EQ(mesh_content_hash(a), mesh_content_hash(coloured));
}

}  // namespace
}  // namespace lapmesh
