#include <gtest/gtest.h>

#include <random>

#include "lapmesh/normals.h"
#include "lapmesh/primitives.h"

namespace lapmesh {
namespace {

TEST(VertexNormals, PointOutwardOnASphere) {
  const Mesh sphere = icosphere(3);
  const Eigen::MatrixX3d normals = vertex_normals(sphere.positions, sphere.triangles);
  ASSERT_EQ(normals.rows(), sphere.vertex_count());
  for (int v = 0; v < sphere.vertex_count(); ++v) {
    EXPECT_NEAR(normals.row(v).norm(), 1.0, 1e-12);
    EXPECT_GT(normals.row(v).dot(sphere.positions.row(v)), 0.999);
  }
}

TEST(VertexNormals, WeightByArea) {
  // Vertex 0 is shared by a large triangle in z = 0 (normal +z) and a small one in x = 0
  // (normal +x) of a quarter of its area: the sum is 2 * (1, 0, 0) * 1/4 + 2 * (0, 0, 1) * 1.
  Eigen::MatrixX3d positions(5, 3);
  positions << 0, 0, 0, 2, 0, 0, 0, 2, 0, 0, 1, 0, 0, 0, 1;
  Eigen::MatrixX3i triangles(2, 3);
  triangles << 0, 1, 2, 0, 3, 4;
  const Eigen::Vector3d expected = Eigen::Vector3d(0.5, 0, 2).normalized();
  EXPECT_LT((vertex_normals(positions, triangles).row(0).transpose() - expected).norm(), 1e-15);
}

TEST(VertexNormals, IsolatedAndDegenerateVerticesGetAFiniteUnitNormal) {
  Eigen::MatrixX3d positions(7, 3);
  positions << 0, 0, 0, 0, 1, 0, 0, 0, 1,  // a proper triangle in x = 0
      5, 5, 5, 6, 6, 6, 7, 7, 7,           // a zero-area (collinear) triangle
      9, 9, 9;                             // no face at all
  Eigen::MatrixX3i triangles(2, 3);
  triangles << 0, 1, 2, 3, 4, 5;
  const Eigen::MatrixX3d normals = vertex_normals(positions, triangles);
  ASSERT_TRUE(normals.allFinite());
  for (int v = 0; v < 3; ++v) EXPECT_EQ(normals.row(v), Eigen::RowVector3d(1, 0, 0));
  for (int v = 3; v < 7; ++v) EXPECT_EQ(normals.row(v), Eigen::RowVector3d(0, 0, 1));
  // Coordinates so large that cross products overflow still give a unit vector.
  positions.topRows(3) *= 1e300;
  EXPECT_TRUE(vertex_normals(positions, triangles).allFinite());
}

// The column loops sum what the row-wise Eigen formulation sums, in the same order: the same bits
// (GLB answers keep their normals).
TEST(VertexNormals, SameBitsAsTheRowwiseSums) {
  Mesh mesh = icosphere(3);
  std::mt19937 random(3);
  std::uniform_real_distribution<double> jitter(-0.05, 0.05);
  for (Eigen::Index i = 0; i < mesh.positions.size(); ++i)
    mesh.positions.data()[i] += jitter(random);
  Eigen::MatrixX3d sums = Eigen::MatrixX3d::Zero(mesh.positions.rows(), 3);
  for (Eigen::Index f = 0; f < mesh.triangles.rows(); ++f) {
    const Eigen::Vector3d a = mesh.positions.row(mesh.triangles(f, 0));
    const Eigen::Vector3d b = mesh.positions.row(mesh.triangles(f, 1));
    const Eigen::Vector3d c = mesh.positions.row(mesh.triangles(f, 2));
    const Eigen::RowVector3d weighted = (b - a).cross(c - a).transpose();
    for (int k = 0; k < 3; ++k) sums.row(mesh.triangles(f, k)) += weighted;
  }
  for (Eigen::Index v = 0; v < sums.rows(); ++v) sums.row(v) /= sums.row(v).norm();
  const Eigen::MatrixX3d normals = vertex_normals(mesh.positions, mesh.triangles);
  EXPECT_EQ((normals - sums).cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace
}  // namespace lapmesh
