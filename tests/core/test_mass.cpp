#include <gtest/gtest.h>

#include "lapmesh/clean.h"
#include "lapmesh/error.h"
#include "lapmesh/io/matrix_market.h"
#include "lapmesh/mass.h"
#include "support.h"

namespace lapmesh {
namespace {

Eigen::VectorXd areas_of_triangle(MassKind kind, const Eigen::Matrix3d& corners) {
  Eigen::MatrixX3d positions = corners;
  Eigen::MatrixX3i triangles(1, 3);
  triangles << 0, 1, 2;
  return vertex_areas(kind, positions, triangles);
}

TEST(MassMatrix, MixedVoronoiOnObtuseTriangleGivesHalfAndQuarters) {
  Eigen::Matrix3d corners;
  corners << 0, 0, 0, 4, 0, 0, 0.5, 0.6, 0;  // obtuse at vertex 2
  const double area = 0.5 * 4 * 0.6;
  const Eigen::VectorXd a = areas_of_triangle(MassKind::voronoi, corners);
  EXPECT_NEAR(a[2], area / 2, 1e-15);
  EXPECT_NEAR(a[0], area / 4, 1e-15);
  EXPECT_NEAR(a[1], area / 4, 1e-15);
}

TEST(MassMatrix, MixedVoronoiOnEquilateralTriangleGivesThirds) {
  Eigen::Matrix3d corners;
  corners << 0, 0, 0, 1, 0, 0, 0.5, std::sqrt(3.0) / 2, 0;
  const double area = std::sqrt(3.0) / 4;
  const Eigen::VectorXd a = areas_of_triangle(MassKind::voronoi, corners);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(a[k], area / 3, 1e-15);
}

TEST(MassMatrix, MixedVoronoiOnAcuteScaleneTriangleIsCircumcentreRegion) {
  // Acute triangle (0,0), (2,0), (0.8,1.5): the circumcentre splits it into three kites whose
  // areas are computed here from the circumcentre directly, not from cotangents.
  Eigen::Matrix3d corners;
  corners << 0, 0, 0, 2, 0, 0, 0.8, 1.5, 0;
  const Eigen::Vector2d p0(0, 0), p1(2, 0), p2(0.8, 1.5);
  const double d =
      2 * (p0.x() * (p1.y() - p2.y()) + p1.x() * (p2.y() - p0.y()) + p2.x() * (p0.y() - p1.y()));
  const Eigen::Vector2d c(
      (p0.squaredNorm() * (p1.y() - p2.y()) + p1.squaredNorm() * (p2.y() - p0.y()) +
       p2.squaredNorm() * (p0.y() - p1.y())) /
          d,
      (p0.squaredNorm() * (p2.x() - p1.x()) + p1.squaredNorm() * (p0.x() - p2.x()) +
       p2.squaredNorm() * (p1.x() - p0.x())) /
          d);
  auto tri = [](Eigen::Vector2d a, Eigen::Vector2d b, Eigen::Vector2d e) {
    return 0.5 * std::abs((b - a).x() * (e - a).y() - (b - a).y() * (e - a).x());
  };
  auto kite = [&](Eigen::Vector2d v, Eigen::Vector2d a, Eigen::Vector2d b) {
    return tri(v, (v + a) / 2, c) + tri(v, c, (v + b) / 2);
  };
  const Eigen::VectorXd a = areas_of_triangle(MassKind::voronoi, corners);
  EXPECT_NEAR(a[0], kite(p0, p1, p2), 1e-14);
  EXPECT_NEAR(a[1], kite(p1, p2, p0), 1e-14);
  EXPECT_NEAR(a[2], kite(p2, p0, p1), 1e-14);
}

TEST(MassMatrix, BothKindsSumToSurfaceAreaAndMatchReference) {
  const auto& reference = test::reference_json();
  for (const std::string name :
       {"hand_lowres", "spot_low_resolution", "fandisk", "stanford-bunny"}) {
    const Mesh mesh = clean_mesh(read_mesh_file(test::test_mesh(name + ".obj")));
    const double area = surface_area(mesh.positions, mesh.triangles);
    for (MassKind kind : {MassKind::voronoi, MassKind::barycentric}) {
      const Eigen::VectorXd a = vertex_areas(kind, mesh.positions, mesh.triangles);
      EXPECT_NEAR(a.sum(), area, 1e-12 * area) << name << " " << to_string(kind);
      EXPECT_GE(a.minCoeff(), 0.0);
      const double expected =
          reference.at(name + ".obj").at(std::string("area.") + to_string(kind));
      EXPECT_NEAR(a.sum(), expected, 1e-12 * expected) << name << " " << to_string(kind);
    }
  }
}

TEST(MassMatrix, MatchesReferenceMatrices) {
  for (const std::string name : {"hand_lowres", "spot_low_resolution"}) {
    const Mesh mesh = clean_mesh(read_mesh_file(test::test_mesh(name + ".obj")));
    for (MassKind kind : {MassKind::voronoi, MassKind::barycentric}) {
      const auto reference = read_matrix_market(
          read_file_bytes(test::reference_file(name + "." + to_string(kind) + ".mass.mtx")));
      const Eigen::VectorXd expected = Eigen::VectorXd(reference.diagonal());
      const auto M = mass_matrix(kind, mesh.positions, mesh.triangles);
      EXPECT_EQ(M.nonZeros(), mesh.vertex_count());
      EXPECT_LT((Eigen::VectorXd(M.diagonal()) - expected).cwiseAbs().maxCoeff(), 1e-14) << name;
    }
  }
}

TEST(MassMatrix, UnknownKindIsAParameterError) {
  EXPECT_THROW(parse_mass_kind("lumped"), ParameterError);
  EXPECT_EQ(parse_mass_kind("barycentric"), MassKind::barycentric);
}

}  // namespace
}  // namespace lapmesh
