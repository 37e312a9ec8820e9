#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include "lapmesh/clean.h"
#include "lapmesh/colormap.h"
#include "lapmesh/error.h"
#include "lapmesh/filters.h"
#include "lapmesh/io/basis_file.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/mesh_hash.h"
#include "lapmesh/primitives.h"
#include "support.h"

namespace lapmesh {
namespace {

using test::dense_eigenbasis;
using test::max_abs;

// A sphere with radial noise: no symmetry, so no repeated eigenvalues at the cut of a partial
// basis, and coordinates with energy in every frequency.
Mesh bumpy_sphere() { return test::bumpy_sphere(7); }

TEST(SpectralFilters, LowpassWithTheFullBasisReturnsTheMesh) {
  const Mesh mesh = bumpy_sphere();
  const int n = mesh.vertex_count();
  for (LaplacianKind kind : {LaplacianKind::cotan, LaplacianKind::graph}) {
    const Eigenbasis basis = dense_eigenbasis(mesh, kind, n);
    const Eigen::MatrixX3d c = spectral_coefficients(basis, mesh.positions);
    EXPECT_LT(max_abs(lowpass_filter(basis, c, n) - mesh.positions), 1e-9) << to_string(kind);
    // Fewer frequencies must change the shape, or the test above proves nothing.
    EXPECT_GT(max_abs(lowpass_filter(basis, c, 10) - mesh.positions), 1e-2) << to_string(kind);
  }
}

// A random basis big enough for several of the filters' row blocks, against plain products.
TEST(SpectralFilters, BlockedProductsMatchPlainProducts) {
  std::mt19937 random(3);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const int n = 20000, k = 7;
  Eigenbasis basis;
  basis.eigenvalues = Eigen::VectorXd::LinSpaced(k, 0.0, 6.0);
  basis.vectors = Eigen::MatrixXd::NullaryExpr(n, k, [&] { return uniform(random); });
  basis.mass = Eigen::VectorXd::NullaryExpr(n, [&] { return 1.5 + uniform(random); });
  const Eigen::MatrixX3d x = Eigen::MatrixX3d::NullaryExpr(n, 3, [&] { return uniform(random); });

  const Eigen::MatrixX3d c = spectral_coefficients(basis, x);
  const Eigen::MatrixX3d c_plain = basis.vectors.transpose() * basis.mass.asDiagonal() * x;
  EXPECT_LT(max_abs(c - c_plain), 1e-9 * max_abs(c_plain));
  EXPECT_LT(max_abs(lowpass_filter(basis, c, 4) - basis.vectors.leftCols(4) * c.topRows(4)), 1e-9);

  Eigen::VectorXd gains(6);
  gains << 0.0, 1.0, 2.5, 2.5, 1.0, -1.0;  // three runs of changed frequencies
  Eigen::MatrixX3d expected = x;
  for (int i = 0; i < gains.size(); ++i)
    expected += (gains[i] - 1.0) * basis.vectors.col(i) * c.row(i);
  EXPECT_LT(max_abs(transfer_filter(basis, x, c, gains) - expected), 1e-9);
}

// The low-pass's own product kernel sums every entry as Eigen's GEMM does, so its answers (and
// the float32 the server sends) are the same bits as those of the plain product.
TEST(SpectralFilters, LowpassIsBitIdenticalToEigensProduct) {
  std::mt19937 random(5);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const int n = 20000, k = 50;  // three row blocks, the last a partial one
  Eigenbasis basis;
  basis.eigenvalues = Eigen::VectorXd::LinSpaced(k, 0.0, 6.0);
  basis.vectors = Eigen::MatrixXd::NullaryExpr(n, k, [&] { return 1e-2 * uniform(random); });
  basis.mass = Eigen::VectorXd::Ones(n);
  const Eigen::MatrixX3d c =
      Eigen::MatrixX3d::NullaryExpr(k, 3, [&] { return 1e2 * uniform(random); });
  for (int keep : {1, 2, 9, 31, 50}) {
    const Eigen::MatrixX3d plain = basis.vectors.leftCols(keep) * c.topRows(keep);
    EXPECT_EQ(max_abs(lowpass_filter(basis, c, keep) - plain), 0.0) << "keep " << keep;
  }
}

// A basis held as float32 (the service's basis_precision) is read entry by entry widened, so every
// filter and colouring answers what its widened float64 copy answers, bit for bit; and the
// difference from the float64 basis it was rounded from is the rounding's (docs/eigenbasis.md
// states it on the test meshes).
TEST(SpectralFilters, Float32BasisFiltersAsItsWidenedCopyWithinTheRoundingOfTheFloat64One) {
  std::mt19937 random(9);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const int n = 20000, k = 12;  // three row blocks, the last a partial one
  Eigenbasis exact;
  exact.eigenvalues = Eigen::VectorXd::LinSpaced(k, 0.0, 6.0);
  exact.vectors = Eigen::MatrixXd::NullaryExpr(n, k, [&] { return 1e-2 * uniform(random); });
  exact.mass = Eigen::VectorXd::NullaryExpr(n, [&] { return 1.5 + uniform(random); });
  const Eigen::MatrixX3d x = Eigen::MatrixX3d::NullaryExpr(n, 3, [&] { return uniform(random); });
  const Eigenbasis single = with_precision(exact, BasisPrecision::float32);
  ASSERT_EQ(single.precision(), BasisPrecision::float32);
  EXPECT_EQ(single.vectors.size(), 0);  // the doubles are freed
  EXPECT_EQ(single.vertex_count(), n);
  EXPECT_EQ(single.vector_count(), k);
  const Eigenbasis widened = with_precision(single, BasisPrecision::float64);
  EXPECT_TRUE(with_precision(widened, BasisPrecision::float32).vectors_float32 ==
              single.vectors_float32);  // the round trip is exact

  const Eigen::MatrixX3d c = spectral_coefficients(single, x);
  EXPECT_TRUE(c == spectral_coefficients(widened, x));
  EXPECT_TRUE(lowpass_filter(single, c, 7) == lowpass_filter(widened, c, 7));
  Eigen::VectorXd gains(6);
  gains << 0.0, 1.0, 2.5, 2.5, 1.0, -1.0;
  EXPECT_TRUE(transfer_filter(single, x, c, gains) == transfer_filter(widened, x, c, gains));
  EXPECT_TRUE(eigenvector_colors(single, 3).colors == eigenvector_colors(widened, 3).colors);
  EXPECT_THROW(eigenvector_colors(single, k), ParameterError);

  // Against the float64 basis: each entry within 2^-24 relative, so a product over k columns
  // within k 2^-24 of the sum of magnitudes; the rounding shows (the test can fail).
  const Eigen::MatrixX3d c_exact = spectral_coefficients(exact, x);
  const Eigen::MatrixX3d low = lowpass_filter(single, c_exact, k);
  const Eigen::MatrixX3d low_exact = lowpass_filter(exact, c_exact, k);
  const double bound =
      std::ldexp(1.0, -24) * max_abs(exact.vectors.cwiseAbs() * c_exact.cwiseAbs());
  EXPECT_LE(max_abs(low - low_exact), bound);
  EXPECT_GT(max_abs(low - low_exact), 0.0);
}

TEST(SpectralFilters, BandrejectThenAddingTheComponentBackIsTheOriginal) {
  const Mesh mesh = bumpy_sphere();
  const Eigenbasis basis = dense_eigenbasis(mesh, LaplacianKind::cotan, 30);
  const Eigen::MatrixX3d c = spectral_coefficients(basis, mesh.positions);
  const std::vector<int> rejected = {0, 3, 7, 8, 29};
  const Eigen::MatrixX3d filtered =
      transfer_filter(basis, mesh.positions, c, bandreject_gains(basis.size(), rejected));
  Eigen::MatrixX3d restored = filtered;
  for (int i : rejected) restored += basis.vectors.col(i) * c.row(i);
  EXPECT_LT(max_abs(restored - mesh.positions), 1e-12);
  EXPECT_GT(max_abs(filtered - mesh.positions), 1e-2);
}

TEST(SpectralFilters, UnitGainsAreTheIdentity) {
  const Mesh mesh = bumpy_sphere();
  const Eigenbasis basis = dense_eigenbasis(mesh, LaplacianKind::cotan, 20);
  const Eigen::MatrixX3d c = spectral_coefficients(basis, mesh.positions);
  EXPECT_EQ(transfer_filter(basis, mesh.positions, c, Eigen::VectorXd::Ones(20)), mesh.positions);
  EXPECT_EQ(transfer_filter(basis, mesh.positions, c, Eigen::VectorXd()), mesh.positions);
  EXPECT_EQ(transfer_filter(basis, mesh.positions, c, heat_gains(basis.eigenvalues, 0.0)),
            mesh.positions);
}

// On a partial basis a transfer filter scales each coefficient by its gain and leaves the part of
// the geometry outside the basis alone: removing frequency 3 changes frequency 3 only.
TEST(SpectralFilters, PartialBasisFiltersChangeOnlyTheirCoefficients) {
  const Mesh mesh = bumpy_sphere();
  const Eigenbasis basis = dense_eigenbasis(mesh, LaplacianKind::cotan, 20);
  const Eigen::MatrixX3d c = spectral_coefficients(basis, mesh.positions);
  const Eigen::MatrixX3d residual = mesh.positions - basis.vectors * c;
  ASSERT_GT(max_abs(residual), 1e-2);  // the basis really is partial

  Eigen::VectorXd exaggerate = Eigen::VectorXd::Ones(12);
  exaggerate.segment(5, 7).setConstant(2.0);  // gains above 1 on frequencies 5..11
  for (const Eigen::VectorXd& gains : {bandreject_gains(20, {3}), exaggerate}) {
    const Eigen::MatrixX3d filtered = transfer_filter(basis, mesh.positions, c, gains);
    const Eigen::MatrixX3d c_filtered = spectral_coefficients(basis, filtered);
    for (int i = 0; i < basis.size(); ++i) {
      const double gain = i < gains.size() ? gains[i] : 1.0;
      EXPECT_LT(max_abs(c_filtered.row(i) - gain * c.row(i)), 1e-12) << "frequency " << i;
    }
    EXPECT_LT(max_abs(filtered - basis.vectors * c_filtered - residual), 1e-12);
  }
}

// With the full basis the heat filter is the heat flow exp(-t M^-1 L) x, computed here by a dense
// matrix exponential; on a partial basis it is the direct sum x + sum_i (e^(-t l_i) - 1) c_i phi_i.
TEST(SpectralFilters, HeatFilterMatchesTheHeatFlow) {
  const Mesh mesh = bumpy_sphere();
  const int n = mesh.vertex_count();
  const double t = 0.01;
  const Eigenbasis full = dense_eigenbasis(mesh, LaplacianKind::cotan, n);
  const Eigen::MatrixX3d c = spectral_coefficients(full, mesh.positions);
  const Eigen::MatrixXd L(cotan_laplacian(mesh.positions, mesh.triangles));
  const Eigen::MatrixXd flow = (-t * full.mass.cwiseInverse().asDiagonal() * L).exp();
  const Eigen::MatrixX3d expected = flow * mesh.positions;
  EXPECT_LT(
      max_abs(transfer_filter(full, mesh.positions, c, heat_gains(full.eigenvalues, t)) - expected),
      1e-9);
  EXPECT_GT(max_abs(expected - mesh.positions), 1e-3);

  Eigenbasis partial = full;
  partial.eigenvalues.conservativeResize(15);
  partial.vectors.conservativeResize(Eigen::NoChange, 15);
  Eigen::MatrixX3d direct = mesh.positions;
  for (int i = 0; i < 15; ++i)
    direct += (std::exp(-t * partial.eigenvalues[i]) - 1.0) * partial.vectors.col(i) * c.row(i);
  EXPECT_LT(max_abs(transfer_filter(partial, mesh.positions, c.topRows(15),
                                    heat_gains(partial.eigenvalues, t)) -
                    direct),
            1e-12);
  const Eigen::VectorXd by_function = gains_of_eigenvalues(
      partial.eigenvalues, [t](double lambda) { return std::exp(-t * lambda); });
  EXPECT_LT(max_abs(by_function - heat_gains(partial.eigenvalues, t)), 1e-15);
}

TEST(SpectralFilters, BadParametersAreClearErrors) {
  const Mesh mesh = bumpy_sphere();
  const Eigenbasis basis = dense_eigenbasis(mesh, LaplacianKind::cotan, 10);
  const Eigen::MatrixX3d& x = mesh.positions;
  const Eigen::MatrixX3d c = spectral_coefficients(basis, x);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(test::parameter_error_of([&] { lowpass_filter(basis, c, 11); }),
            "low-pass: the number of frequencies kept must be between 1 and the basis size 10, "
            "got 11");
  EXPECT_NE(test::parameter_error_of([&] { lowpass_filter(basis, c, -2); }).find("got -2"),
            std::string::npos);
  EXPECT_NE(test::parameter_error_of([&] { lowpass_filter(basis, c, 0); }).find("got 0"),
            std::string::npos);
  EXPECT_EQ(test::parameter_error_of([&] {
              bandreject_gains(10, {2, 10});
            }),
            "band-reject: frequency 10 is out of range; the eigenbasis has 10 (0 to 9)");
  EXPECT_NE(test::parameter_error_of([&] { bandreject_gains(10, {-1}); }).find("frequency -1"),
            std::string::npos);
  Eigen::VectorXd gains = Eigen::VectorXd::Ones(5);
  gains[4] = nan;
  EXPECT_EQ(test::parameter_error_of([&] { transfer_filter(basis, x, c, gains); }),
            "transfer filter: gain 4 is not a finite number");
  EXPECT_EQ(
      test::parameter_error_of([&] { transfer_filter(basis, x, c, Eigen::VectorXd::Ones(11)); }),
      "transfer filter: 11 gains given but the eigenbasis has only 10 frequencies");
  EXPECT_EQ(test::parameter_error_of([&] { heat_gains(basis.eigenvalues, -1.0); }),
            "heat filter: the time t must be a finite number >= 0, got -1");
  EXPECT_NE(test::parameter_error_of([&] { heat_gains(basis.eigenvalues, nan); }).find("got nan"),
            std::string::npos);
  EXPECT_NE(test::parameter_error_of([&] {
              gains_of_eigenvalues(basis.eigenvalues, [](double) { return 1.0 / 0.0; });
            }).find("is not a finite number"),
            std::string::npos);
  EXPECT_EQ(test::parameter_error_of([&] { spectral_coefficients(basis, x.topRows(100)); }),
            "the mesh has 100 vertices but the eigenbasis was computed for 162");
  EXPECT_EQ(
      test::parameter_error_of([&] { transfer_filter(basis, x, c.topRows(9), gains.head(2)); }),
      "expected 10 spectral coefficients (one per basis vector), got 9");
}

TEST(EigenvectorColors, MapIsSymmetricAboutZero) {
  EXPECT_EQ(diverging_color(0.0), Eigen::Vector3d(1.0, 1.0, 1.0));
  EXPECT_EQ(diverging_color(1.0), Eigen::Vector3d(0.8, 0.1, 0.1));
  EXPECT_EQ(diverging_color(-1.0), Eigen::Vector3d(0.1, 0.1, 0.8));
  EXPECT_EQ(diverging_color(7.0), diverging_color(1.0));  // clamped
  for (double s : {0.1, 0.25, 0.5, 0.9}) {
    const Eigen::Vector3d plus = diverging_color(s), minus = diverging_color(-s);
    EXPECT_EQ(plus, Eigen::Vector3d(minus[2], minus[1], minus[0])) << s;
    EXPECT_GT(plus[0], plus[2]) << s;  // positive is red
  }
}

TEST(EigenvectorColors, NegatingTheVectorSwapsRedAndBlue) {
  const Mesh mesh = bumpy_sphere();
  Eigenbasis basis = dense_eigenbasis(mesh, LaplacianKind::cotan, 6);
  const ScalarColors colors = eigenvector_colors(basis, 4);
  const Eigen::VectorXd phi = basis.vectors.col(4);
  EXPECT_EQ(colors.colors.rows(), mesh.vertex_count());
  EXPECT_EQ(colors.min_value, phi.minCoeff());
  EXPECT_EQ(colors.max_value, phi.maxCoeff());
  EXPECT_EQ(colors.scale, phi.cwiseAbs().maxCoeff());
  EXPECT_GE(colors.colors.minCoeff(), 0.0);
  EXPECT_LE(colors.colors.maxCoeff(), 1.0);

  basis.vectors.col(4) = -phi;
  const ScalarColors negated = eigenvector_colors(basis, 4);
  EXPECT_EQ(negated.scale, colors.scale);
  EXPECT_EQ(negated.min_value, -colors.max_value);
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    EXPECT_EQ(negated.colors(v, 0), colors.colors(v, 2)) << v;
    EXPECT_EQ(negated.colors(v, 1), colors.colors(v, 1)) << v;
    EXPECT_EQ(negated.colors(v, 2), colors.colors(v, 0)) << v;
  }
  // The vertex of largest magnitude is fully saturated.
  Eigen::Index extreme;
  phi.cwiseAbs().maxCoeff(&extreme);
  EXPECT_EQ(Eigen::Vector3d(colors.colors.row(extreme)),
            diverging_color(phi[extreme] > 0 ? 1.0 : -1.0));
}

TEST(EigenvectorColors, ZeroFieldIsWhiteAndBadIndexIsAnError) {
  const ScalarColors white = diverging_colors(Eigen::VectorXd::Zero(4));
  EXPECT_EQ(white.colors, Eigen::MatrixX3d::Ones(4, 3));
  EXPECT_EQ(white.scale, 0.0);
  const Mesh mesh = bumpy_sphere();
  const Eigenbasis basis = dense_eigenbasis(mesh, LaplacianKind::graph, 6);
  EXPECT_EQ(test::parameter_error_of([&] { eigenvector_colors(basis, 6); }),
            "eigenvector 6 is out of range; the eigenbasis has 6 (0 to 5)");
  EXPECT_NE(test::parameter_error_of([&] { eigenvector_colors(basis, -1); }).find("eigenvector -1"),
            std::string::npos);
}

}  // namespace
}  // namespace lapmesh
