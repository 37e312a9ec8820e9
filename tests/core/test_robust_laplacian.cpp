// The robust Laplacian (robust_laplacian.h) against geometry-central's buildTuftedLaplacian
// (tests/data/reference/robust/, see tests/data/README.md) and against known truths.
#include <cmath>
#include <set>
#include <utility>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "lapmesh/clean.h"
#include "lapmesh/editing.h"
#include "lapmesh/io/matrix_market.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/operators.h"
#include "lapmesh/primitives.h"
#include "lapmesh/robust_laplacian.h"
#include "lapmesh/smoothing.h"
#include "lapmesh/spectrum.h"
#include "support.h"

namespace lapmesh {
namespace {

std::string robust_file(const std::string& name) { return test::reference_file("robust/" + name); }

const nlohmann::json& robust_json() {
  static const nlohmann::json json =
      nlohmann::json::parse(read_file_bytes(robust_file("robust.json")));
  return json;
}

// The meshes as the reference read them: cleaned (unreferenced vertices dropped), not welded.
Mesh reference_mesh(const std::string& name) {
  const std::string bundled = test::test_mesh(name + ".obj");
  return clean_mesh(
      read_mesh_file(std::filesystem::exists(bundled) ? bundled : robust_file(name + ".obj")),
      nullptr, {WeldOptions::Mode::off});
}

double off_diagonal_max(const Eigen::SparseMatrix<double>& L) {
  double worst = -INFINITY;
  for (int c = 0; c < L.outerSize(); ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, c); it; ++it)
      if (it.row() != it.col()) worst = std::max(worst, it.value());
  return worst;
}

// Vertex pairs joined by an edge of the intrinsic triangulation whose weight is within the flip
// tolerance of zero: where another flip order may end with the other diagonal of a (nearly)
// cocircular quad, as valid. L's entries there may differ from the reference beyond rounding;
// found as the pairs whose entry (in either matrix) is within the tolerance of zero, and their
// quads' rows, which such a flip also changes.
std::set<int> tie_rows(const Eigen::SparseMatrix<double>& a, const Eigen::SparseMatrix<double>& b) {
  std::set<int> rows;
  for (const auto* L : {&a, &b})
    for (int c = 0; c < L->outerSize(); ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(*L, c); it; ++it)
        if (it.row() != it.col() && std::abs(it.value()) <= 1e-6) {
          rows.insert(static_cast<int>(it.row()));
          rows.insert(static_cast<int>(it.col()));
        }
  return rows;
}

TEST(RobustLaplacian, MatchesGeometryCentralEntryForEntry) {
  for (const std::string name : {"hand_lowres", "spot_low_resolution", "fins"}) {
    SCOPED_TRACE(name);
    const Mesh mesh = reference_mesh(name);
    const RobustLaplacian robust = robust_laplacian(mesh.positions, mesh.triangles);
    const auto L = read_matrix_market(read_file_bytes(robust_file(name + ".robust.laplacian.mtx")));
    const auto M = read_matrix_market(read_file_bytes(robust_file(name + ".robust.mass.mtx")));
    ASSERT_EQ(robust.laplacian.rows(), L.rows());
    const std::set<int> ties = tie_rows(robust.laplacian, L);
    // Entries are cotangent weights, dimensionless: relative to max(1, |reference|).
    const Eigen::SparseMatrix<double> difference = robust.laplacian - L;
    int compared = 0;
    for (int c = 0; c < difference.outerSize(); ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(difference, c); it; ++it) {
        if (ties.count(static_cast<int>(it.row())) || ties.count(static_cast<int>(it.col())))
          continue;
        ++compared;
        const double reference = L.coeff(it.row(), it.col());
        EXPECT_LE(std::abs(it.value()), 1e-6 * std::max(1.0, std::abs(reference)))
            << "L(" << it.row() << ", " << it.col() << ")";
      }
    EXPECT_GT(compared, 0);
    // The meshes bundled here need no tie exemption: say so, so that a change is seen.
    EXPECT_TRUE(ties.empty()) << ties.size() << " rows touch a weight within 1e-6 of zero";
    for (int v = 0; v < mesh.vertex_count(); ++v)
      EXPECT_NEAR(robust.mass[v], M.coeff(v, v), 1e-12 * M.coeff(v, v)) << "M(" << v << ")";
  }
}

// The reference's traces, mass sums and off-diagonal maxima (robust.json), the bundled meshes
// with and without matrices.
TEST(RobustLaplacian, TraceMassSumAndLargestOffDiagonalMatchTheReference) {
  for (const std::string name :
       {"hand_lowres", "spot_low_resolution", "fins", "fandisk", "spot_low_fan"}) {
    SCOPED_TRACE(name);
    const nlohmann::json& reference = robust_json().at(name);
    const Mesh mesh = reference_mesh(name);
    ASSERT_EQ(mesh.vertex_count(), reference.at("n").get<int>());
    const RobustLaplacian robust = robust_laplacian(mesh.positions, mesh.triangles);
    const double trace = robust.laplacian.diagonal().sum();
    EXPECT_NEAR(trace, reference.at("trace_L").get<double>(), 1e-6 * trace);
    EXPECT_NEAR(robust.mass.sum(), reference.at("sum_M").get<double>(), 1e-6 * robust.mass.sum());
    EXPECT_NEAR(off_diagonal_max(robust.laplacian), reference.at("max_offdiagonal").get<double>(),
                1e-6);
  }
}

TEST(RobustLaplacian, EigenvaluesMatchTheReference) {
  for (const std::string name :
       {"hand_lowres", "spot_low_resolution", "fins", "fandisk", "spot_low_fan"}) {
    SCOPED_TRACE(name);
    const auto expected = robust_json().at(name).at("eigenvalues").get<std::vector<double>>();
    const Mesh mesh = reference_mesh(name);
    SpectrumOptions options;
    options.k = static_cast<int>(expected.size());
    const Eigenbasis basis =
        compute_eigenbasis(mesh, LaplacianKind::robust, MassKind::barycentric, options);
    ASSERT_EQ(basis.size(), options.k);
    // Relative to the eigenvalue, and to the first non-zero one for the zero eigenvalue.
    for (int i = 0; i < options.k; ++i)
      EXPECT_NEAR(basis.eigenvalues[i], expected[i],
                  1e-6 * std::max(std::abs(expected[i]), expected[1]))
          << "lambda_" << i;
  }
}

TEST(RobustLaplacian, KnownTruthsOnEveryTestMesh) {
  for (const std::string name :
       {"hand_lowres", "spot_low_resolution", "fins", "fandisk", "spot_low_fan"}) {
    SCOPED_TRACE(name);
    const Mesh mesh = reference_mesh(name);
    const RobustLaplacian robust = robust_laplacian(mesh.positions, mesh.triangles);
    const Eigen::SparseMatrix<double>& L = robust.laplacian;
    EXPECT_LE(off_diagonal_max(L), 1e-6);  // the flip tolerance
    const Eigen::VectorXd row_sums = L * Eigen::VectorXd::Ones(L.cols());
    EXPECT_LE(row_sums.cwiseAbs().maxCoeff(), 1e-12 * L.diagonal().cwiseAbs().maxCoeff());
    const Eigen::SparseMatrix<double> asymmetry = L - Eigen::SparseMatrix<double>(L.transpose());
    EXPECT_LE(asymmetry.coeffs().cwiseAbs().maxCoeff(), 1e-14 * L.diagonal().maxCoeff());
    EXPECT_GT(robust.mass.minCoeff(), 0.0);
  }
}

TEST(RobustLaplacian, FlipsAndMollifiesOnlyWhereNeeded) {
  // spot_low_fan has zero-area triangles: mollified, and flipped.
  const Mesh fan = reference_mesh("spot_low_fan");
  const RobustLaplacian robust = robust_laplacian(fan.positions, fan.triangles);
  EXPECT_GT(robust.mollification, 0.0);
  EXPECT_GT(robust.flips, 0);
  // An icosphere is manifold and Delaunay: nothing to mollify, nothing to flip.
  const Mesh sphere = icosphere(3);
  const RobustLaplacian round = robust_laplacian(sphere.positions, sphere.triangles);
  EXPECT_EQ(round.mollification, 0.0);
  EXPECT_EQ(round.flips, 0);
}

TEST(RobustLaplacian, EqualsCotanOnAnIcosphere) {
  const Mesh sphere = icosphere(3);
  const RobustLaplacian robust = robust_laplacian(sphere.positions, sphere.triangles);
  const Eigen::MatrixXd difference =
      Eigen::MatrixXd(robust.laplacian) -
      Eigen::MatrixXd(cotan_laplacian(sphere.positions, sphere.triangles));
  EXPECT_LE(difference.cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::VectorXd areas =
      vertex_areas(MassKind::barycentric, sphere.positions, sphere.triangles);
  EXPECT_LE((robust.mass - areas).cwiseAbs().maxCoeff(), 1e-14 * areas.maxCoeff());
}

TEST(RobustLaplacian, SphereEigenvaluesAreLTimesLPlusOne) {
  const Mesh sphere = icosphere(4);  // 2,562 vertices
  SpectrumOptions options;
  options.k = 16;
  const Eigenbasis basis =
      compute_eigenbasis(sphere, LaplacianKind::robust, MassKind::barycentric, options);
  EXPECT_NEAR(basis.eigenvalues[0], 0.0, 1e-8);
  // l(l+1) with multiplicity 2l+1, l = 1..3.
  int i = 1;
  for (int l = 1; l <= 3; ++l)
    for (int copy = 0; copy < 2 * l + 1; ++copy, ++i)
      EXPECT_NEAR(basis.eigenvalues[i], l * (l + 1), 5e-3 * l * (l + 1)) << "lambda_" << i;
}

TEST(RobustLaplacian, WorksWhereTheCotanSpectrumHasAVertexWithoutArea) {
  const Mesh fan = reference_mesh("spot_low_fan");
  SpectrumOptions options;
  options.k = 5;
  try {
    compute_eigenbasis(fan, LaplacianKind::cotan, MassKind::voronoi, options);
    FAIL() << "the cotan spectrum of spot_low_fan should have no area at some vertex";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("has no area"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("robust"), std::string::npos) << e.what();
  }
  const Eigenbasis basis =
      compute_eigenbasis(fan, LaplacianKind::robust, MassKind::barycentric, options);
  EXPECT_EQ(basis.size(), 5);
}

TEST(RobustLaplacian, EditsWhereTheCotanEditorHasAVertexWithoutArea) {
  const Mesh fan = reference_mesh("spot_low_fan");
  const Eigen::VectorXd area = vertex_areas(MassKind::voronoi, fan.positions, fan.triangles);
  int bare = 0;
  while (area[bare] > 0) ++bare;
  EditRegion region;
  region.roi = vertices_within_distance(fan, bare, 0.05);
  region.handles = {bare};
  try {
    LaplacianEditor(fan, LaplacianKind::cotan, region);
    FAIL() << "vertex " << bare << " has no area for the cotan editor";
  } catch (const ParameterError& e) {
    EXPECT_NE(std::string(e.what()).find("robust"), std::string::npos) << e.what();
  }
  const LaplacianEditor editor(fan, LaplacianKind::robust, region);
  Eigen::MatrixX3d target = fan.positions.row(bare);
  target(0, 1) += 0.01;
  const Eigen::MatrixX3d moved = editor.solve(target);
  EXPECT_TRUE(moved.allFinite());
  EXPECT_EQ(Eigen::Vector3d(moved.row(bare)), Eigen::Vector3d(target.row(0)));
}

TEST(RobustLaplacian, SmoothingWithRobustWeights) {
  EXPECT_EQ(parse_smoothing_weights("robust"), SmoothingWeights::robust);
  EXPECT_STREQ(to_string(SmoothingWeights::robust), "robust");
  // On an icosphere the robust Laplacian is the cotan one: the same smoothing.
  const Mesh sphere = icosphere(3);
  EXPECT_LE(test::max_distance(explicit_smoothing(sphere, SmoothingWeights::robust, 0.5, 5),
                               explicit_smoothing(sphere, SmoothingWeights::cotan, 0.5, 5)),
            1e-12);
  EXPECT_LE(test::max_distance(implicit_smoothing(sphere, SmoothingWeights::robust, 1e-3, 3),
                               implicit_smoothing(sphere, SmoothingWeights::cotan, 1e-3, 3,
                                                  MassKind::barycentric)),
            1e-12);
  // Where cotan weights are negative and areas zero, robust smoothing moves every vertex finitely.
  const Mesh fan = reference_mesh("spot_low_fan");
  const Eigen::MatrixX3d smoothed = implicit_smoothing(
      fan, SmoothingWeights::robust, default_implicit_time_step(fan, SmoothingWeights::robust), 2);
  EXPECT_TRUE(smoothed.allFinite());
  EXPECT_GT(test::max_distance(smoothed, fan.positions), 0.0);
}

TEST(RobustLaplacian, OperatorsBuildLAndMFromOneTriangulationForEitherMass) {
  const Mesh mesh = reference_mesh("fins");
  const RobustLaplacian robust = robust_laplacian(mesh.positions, mesh.triangles);
  for (MassKind mass : {MassKind::barycentric, MassKind::voronoi}) {
    const LaplaceOperators ops =
        laplace_operators(LaplacianKind::robust, mass, mesh.positions, mesh.triangles);
    EXPECT_EQ((Eigen::MatrixXd(ops.laplacian) - Eigen::MatrixXd(robust.laplacian)).norm(), 0.0);
    EXPECT_EQ((ops.mass - robust.mass).norm(), 0.0);
  }
  EXPECT_EQ(parse_laplacian_kind("robust"), LaplacianKind::robust);
  EXPECT_STREQ(to_string(LaplacianKind::robust), "robust");
}

}  // namespace
}  // namespace lapmesh
