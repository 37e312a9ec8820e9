#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "lapmesh/clean.h"
#include "lapmesh/io/matrix_market.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/primitives.h"
#include "support.h"

namespace lapmesh {
namespace {

Mesh load_clean(const std::string& name) {
  return clean_mesh(read_mesh_file(test::test_mesh(name)));
}

double max_abs_difference(const Eigen::SparseMatrix<double>& a,
                          const Eigen::SparseMatrix<double>& b) {
  Eigen::SparseMatrix<double> d = a - b;
  double worst = 0.0;
  for (int k = 0; k < d.outerSize(); ++k)
    for (Eigen::SparseMatrix<double>::InnerIterator it(d, k); it; ++it)
      worst = std::max(worst, std::abs(it.value()));
  return worst;
}

TEST(GraphLaplacian, EqualsDegreeMinusAdjacencyOnHandCheckedMesh) {
  // A square split into two triangles plus a third triangle hanging off edge 1-2:
  //   vertices 0..4, edges 01 12 20 23 30 14 42.
  Eigen::MatrixX3i triangles(3, 3);
  triangles << 0, 1, 2, 0, 2, 3, 1, 4, 2;
  Eigen::MatrixXd expected(5, 5);
  expected << 3, -1, -1, -1, 0,  //
      -1, 3, -1, 0, -1,          //
      -1, -1, 4, -1, -1,         //
      -1, 0, -1, 2, 0,           //
      0, -1, -1, 0, 2;
  const Eigen::MatrixXd L = Eigen::MatrixXd(graph_laplacian(triangles, 5));
  EXPECT_EQ(L, expected);
}

TEST(GraphLaplacian, MatchesReferenceMatrices) {
  for (const std::string name : {"hand_lowres", "spot_low_resolution"}) {
    const Mesh mesh = load_clean(name + ".obj");
    const auto reference =
        read_matrix_market(read_file_bytes(test::reference_file(name + ".graph.laplacian.mtx")));
    EXPECT_EQ(max_abs_difference(graph_laplacian(mesh.triangles, mesh.vertex_count()), reference),
              0.0)
        << name;
  }
}

TEST(CotanLaplacian, MatchesReferenceMatricesTo1e10) {
  for (const std::string name : {"hand_lowres", "spot_low_resolution"}) {
    const Mesh mesh = load_clean(name + ".obj");
    const auto reference =
        read_matrix_market(read_file_bytes(test::reference_file(name + ".cotan.laplacian.mtx")));
    const auto L = cotan_laplacian(mesh.positions, mesh.triangles);
    ASSERT_EQ(L.rows(), reference.rows()) << name;
    EXPECT_LT(max_abs_difference(L, reference), 1e-10) << name;
    EXPECT_EQ(L.nonZeros(), reference.nonZeros()) << name;
  }
}

TEST(CotanLaplacian, SymmetricRowsSumToZeroAndPositiveSemiDefinite) {
  for (const std::string name : {"hand_lowres.obj", "spot_low_resolution.obj"}) {
    const Mesh mesh = load_clean(name);
    const auto L = cotan_laplacian(mesh.positions, mesh.triangles);
    Eigen::SparseMatrix<double> Lt = L.transpose();
    EXPECT_EQ(max_abs_difference(L, Lt), 0.0) << name;
    const Eigen::VectorXd row_sums = L * Eigen::VectorXd::Ones(L.cols());
    EXPECT_LT(row_sums.cwiseAbs().maxCoeff(), 1e-12) << name;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig{Eigen::MatrixXd(L)};
    const double scale = eig.eigenvalues().cwiseAbs().maxCoeff();
    EXPECT_GT(eig.eigenvalues().minCoeff(), -1e-12 * scale) << name;
    // Exactly one zero eigenvalue: both meshes are connected.
    EXPECT_GT(eig.eigenvalues()(1), 1e-6 * scale) << name;
  }
}

TEST(CotanLaplacian, LinearPrecisionOnJitteredPlanarMesh) {
  const Mesh grid = planar_grid(24, 17, 0.3, 7);
  const auto L = cotan_laplacian(grid.positions, grid.triangles);
  const Eigen::VectorXd linear = 2.5 * grid.positions.col(0) - 1.25 * grid.positions.col(1) +
                                 Eigen::VectorXd::Constant(grid.vertex_count(), 0.75);
  const Eigen::VectorXd image = L * linear;
  int interior = 0;
  for (int v = 0; v < grid.vertex_count(); ++v) {
    const double x = grid.positions(v, 0), y = grid.positions(v, 1);
    if (x <= 0 || x >= 1 || y <= 0 || y >= 1) continue;
    ++interior;
    EXPECT_NEAR(image[v], 0.0, 1e-12) << "vertex " << v;
  }
  EXPECT_EQ(interior, 23 * 16);
  // And not trivially: boundary vertices do feel the linear function.
  EXPECT_GT(image.cwiseAbs().maxCoeff(), 1e-3);
}

TEST(CotanLaplacian, DegenerateTrianglesContributeNothingAndNeedlesStayFinite) {
  // Triangle 0 is a square's half; triangle 1 is flat (vertex 3 on segment 0-2);
  // triangle 2 is a needle with an angle of about 0.06 degrees.
  Eigen::MatrixX3d positions(5, 3);
  positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0.5, 0.5, 0, 0.5, -1000, 0;
  Eigen::MatrixX3i triangles(3, 3);
  triangles << 0, 1, 2, 0, 3, 2, 0, 4, 1;
  EXPECT_FALSE(is_degenerate_triangle(positions.row(0), positions.row(1), positions.row(2)));
  EXPECT_TRUE(is_degenerate_triangle(positions.row(0), positions.row(3), positions.row(2)));
  EXPECT_FALSE(is_degenerate_triangle(positions.row(0), positions.row(4), positions.row(1)));
  const Eigen::MatrixXd L = Eigen::MatrixXd(cotan_laplacian(positions, triangles));
  EXPECT_TRUE(L.allFinite());
  EXPECT_EQ(L.row(3).cwiseAbs().sum(), 0.0);  // only in the flat triangle
  // Edge 0-1 is opposite the 45-degree corner 2 of triangle 0 and the needle's tip 4.
  const Eigen::Vector3d u = positions.row(0) - positions.row(4),
                        w = positions.row(1) - positions.row(4);
  const double needle_cot = u.dot(w) / u.cross(w).norm();
  EXPECT_GT(needle_cot, 999.0);
  EXPECT_NEAR(L(0, 1), -(1.0 + needle_cot) / 2.0, 1e-12 * needle_cot);
}

}  // namespace
}  // namespace lapmesh
