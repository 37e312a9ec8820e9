#include <gtest/gtest.h>

#include "lapmesh/clean.h"
#include "lapmesh/primitives.h"
#include "lapmesh/report.h"
#include "support.h"

namespace lapmesh {
namespace {

MeshReport report_of_file(const std::string& name) {
  CleaningStats stats;
  const Mesh mesh = clean_mesh(read_mesh_file(test::test_mesh(name)), &stats);
  return mesh_report(mesh, stats);
}

MeshReport report_of(const Eigen::MatrixX3d& positions, const Eigen::MatrixX3i& triangles) {
  Mesh raw;
  raw.positions = positions;
  raw.triangles = triangles;
  CleaningStats stats;
  const Mesh mesh = clean_mesh(raw, &stats);
  return mesh_report(mesh, stats);
}

TEST(MeshReport, SharedMeshesMatchTheirDocumentedFacts) {
  struct Expected {
    const char* name;
    int vertices, faces, loops, removed;
  };
  for (const Expected& e : {Expected{"hand_lowres.obj", 810, 1602, 1, 0},
                            Expected{"spot_low_resolution.obj", 829, 1654, 0, 0},
                            Expected{"fandisk.obj", 6475, 12946, 0, 0},
                            Expected{"stanford-bunny.obj", 34834, 69451, 5, 1113}}) {
    const MeshReport r = report_of_file(e.name);
    EXPECT_EQ(r.vertices, e.vertices) << e.name;
    EXPECT_EQ(r.faces, e.faces) << e.name;
    EXPECT_EQ(r.boundary_loops, e.loops) << e.name;
    EXPECT_EQ(r.removed_unreferenced_vertices, e.removed) << e.name;
    EXPECT_EQ(r.components, 1) << e.name;
    EXPECT_EQ(r.non_manifold_edges, 0) << e.name;
    EXPECT_EQ(r.non_manifold_vertices, 0) << e.name;
    EXPECT_EQ(r.degenerate_faces, 0) << e.name;
    EXPECT_EQ(r.vertices,
              test::reference_json().at(e.name).at("vertices_after_cleaning").get<int>());
  }
  const MeshReport bunny = report_of_file("stanford-bunny.obj");
  ASSERT_FALSE(bunny.warnings.empty());
  EXPECT_NE(bunny.warnings[0].find("removed 1113 vertices"), std::string::npos)
      << bunny.warnings[0];
}

TEST(MeshReport, CountsComponentsNonManifoldEdgesAndVertices) {
  Eigen::MatrixX3d p(8, 3);
  p << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0,  // fin: three faces on edge 0-1
      5, 5, 5, 6, 5, 5, 5, 6, 5;                      // a separate triangle
  Eigen::MatrixX3i t(4, 3);
  t << 0, 1, 2, 1, 0, 3, 0, 1, 4, 5, 6, 7;
  const MeshReport fin = report_of(p, t);
  EXPECT_EQ(fin.components, 2);
  EXPECT_EQ(fin.non_manifold_edges, 1);
  EXPECT_EQ(fin.non_manifold_vertices, 0);

  // Bow tie: two triangles touching at vertex 0 only.
  Eigen::MatrixX3d q(5, 3);
  q << 0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0;
  Eigen::MatrixX3i u(2, 3);
  u << 0, 1, 2, 0, 3, 4;
  const MeshReport bow = report_of(q, u);
  EXPECT_EQ(bow.components, 1);
  EXPECT_EQ(bow.non_manifold_edges, 0);
  EXPECT_EQ(bow.non_manifold_vertices, 1);
  EXPECT_EQ(bow.boundary_loops, 1);  // the two rims touch at the shared vertex
}

TEST(MeshReport, CleaningDropsRepeatedIndexFacesAndUnusedVerticesKeepingOrder) {
  Eigen::MatrixX3d p(6, 3);
  p << 9, 9, 9, 0, 0, 0, 1, 0, 0, 0, 1, 0, 7, 7, 7, 1, 1, 0;
  Eigen::MatrixX3i t(3, 3);
  t << 1, 2, 3, 2, 5, 3, 4, 4, 1;  // the last one repeats vertex 4
  CleaningStats stats;
  Mesh input;
  input.positions = p;
  input.triangles = t;
  const Mesh cleaned = clean_mesh(input, &stats);
  EXPECT_EQ(stats.removed_unreferenced_vertices, 2);
  EXPECT_EQ(stats.removed_repeated_index_faces, 1);
  ASSERT_EQ(cleaned.vertex_count(), 4);
  EXPECT_EQ(cleaned.positions.row(0), p.row(1));
  EXPECT_EQ(cleaned.positions.row(3), p.row(5));
  Eigen::MatrixX3i expected(2, 3);
  expected << 0, 1, 2, 1, 3, 2;
  EXPECT_EQ(cleaned.triangles, expected);
}

TEST(MeshReport, ZeroAreaFacesAreCountedAndAreaExcludesThem) {
  Eigen::MatrixX3d p(4, 3);
  p << 0, 0, 0, 2, 0, 0, 0, 2, 0, 1, 0, 0;
  Eigen::MatrixX3i t(2, 3);
  t << 0, 1, 2, 0, 3, 1;  // the second is flat
  const MeshReport r = report_of(p, t);
  EXPECT_EQ(r.degenerate_faces, 1);
  EXPECT_DOUBLE_EQ(r.area, 2.0);
  EXPECT_EQ(r.bbox_max, Eigen::Vector3d(2, 2, 0));
}

TEST(MeshReport, CountsNegativeCotanWeightsAndSuggestsTheRobustLaplacian) {
  // Two flat triangles on edge 0-1 with apexes close to it: the angles opposite that edge are
  // ~157 degrees, so its weight (cot a + cot b) / 2 is negative; the four boundary edges' are not.
  Eigen::MatrixX3d p(4, 3);
  p << 0, 0, 0, 1, 0, 0, 0.5, 0.1, 0, 0.5, -0.1, 0;
  Eigen::MatrixX3i t(2, 3);
  t << 0, 1, 2, 1, 0, 3;
  const MeshReport r = report_of(p, t);
  EXPECT_EQ(r.negative_cotan_weights, 1);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.back().find("robust"), std::string::npos) << r.warnings.back();
  // Apexes far from the edge (right angles at most): no negative weight, no warning.
  p.row(2) << 0.5, 0.5, 0;
  p.row(3) << 0.5, -0.5, 0;
  const MeshReport square = report_of(p, t);
  EXPECT_EQ(square.negative_cotan_weights, 0);
  EXPECT_TRUE(square.warnings.empty());
  EXPECT_EQ(report_of(icosphere(3).positions, icosphere(3).triangles).negative_cotan_weights, 0);
}

}  // namespace
}  // namespace lapmesh
