#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "lapmesh/clean.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/primitives.h"
#include "lapmesh/report.h"
#include "mesh/report_parts.h"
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

// The report's counts the plain way, from their definitions: maps of edges, breadth-first
// searches, cotangents from the angle formula. Slow, and independent of report.cpp's method.
MeshReport reference_report(const Mesh& mesh) {
  const int n = mesh.vertex_count(), m = mesh.face_count();
  const auto& t = mesh.triangles;
  MeshReport r;
  auto count_pieces = [](const std::set<int>& nodes,
                         const std::function<std::vector<int>(int)>& neighbours) {
    std::set<int> seen;
    int pieces = 0;
    for (int start : nodes) {
      if (!seen.insert(start).second) continue;
      ++pieces;
      std::vector<int> stack{start};
      while (!stack.empty()) {
        const int x = stack.back();
        stack.pop_back();
        for (int y : neighbours(x))
          if (seen.insert(y).second) stack.push_back(y);
      }
    }
    return pieces;
  };
  std::map<std::pair<int, int>, std::vector<double>> edges;  // half cotangents, face order
  std::vector<std::vector<int>> vertex_faces(n);
  for (int f = 0; f < m; ++f) {
    const Eigen::Vector3d p[3] = {mesh.positions.row(t(f, 0)), mesh.positions.row(t(f, 1)),
                                  mesh.positions.row(t(f, 2))};
    const bool flat = is_degenerate_triangle(p[0], p[1], p[2]);
    r.degenerate_faces += flat;
    for (int k = 0; k < 3; ++k) {
      vertex_faces[t(f, k)].push_back(f);
      const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], w = p[(k + 2) % 3] - p[k];
      const double half_cot = flat ? 0.0 : 0.5 * u.dot(w) / u.cross(w).norm();
      edges[std::minmax(t(f, (k + 1) % 3), t(f, (k + 2) % 3))].push_back(half_cot);
    }
  }
  std::map<int, std::vector<int>> graph, boundary;
  for (const auto& [edge, cots] : edges) {
    graph[edge.first].push_back(edge.second);
    graph[edge.second].push_back(edge.first);
    if (cots.size() == 1) {
      boundary[edge.first].push_back(edge.second);
      boundary[edge.second].push_back(edge.first);
    }
    r.non_manifold_edges += cots.size() > 2;
    double weight = 0.0;
    for (double c : cots) weight += c;
    r.negative_cotan_weights += weight < -1e-12;
  }
  std::set<int> all, rim;
  for (int v = 0; v < n; ++v) all.insert(v);
  for (const auto& entry : boundary) rim.insert(entry.first);
  r.components = count_pieces(all, [&](int v) { return graph[v]; });
  r.boundary_loops = count_pieces(rim, [&](int v) { return boundary[v]; });
  for (int v = 0; v < n; ++v) {
    const std::vector<int>& faces = vertex_faces[v];
    auto shares_edge_at_v = [&](int f, int g) {
      int shared = 0;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) shared += t(f, a) == t(g, b) && t(f, a) != v;
      return shared > 0;
    };
    std::set<int> corners(faces.begin(), faces.end());
    const int fans = count_pieces(corners, [&](int f) {
      std::vector<int> out;
      for (int g : faces)
        if (g != f && shares_edge_at_v(f, g)) out.push_back(g);
      return out;
    });
    r.non_manifold_vertices += fans > 1;
  }
  return r;
}

// Pieces of icospheres with random faces left out (boundaries, bow ties, several components),
// fins (extra faces on existing edges: non-manifold edges), flat faces and two spheres touching
// at a vertex.
Mesh awkward_mesh(unsigned seed, int subdivisions = 2) {
  std::mt19937 random(seed);
  const Mesh sphere = icosphere(subdivisions);
  Mesh out;
  std::vector<Eigen::RowVector3d> points;
  std::vector<Eigen::RowVector3i> faces;
  for (int copy = 0; copy < 3; ++copy) {
    const int base = static_cast<int>(points.size());
    for (int v = 0; v < sphere.vertex_count(); ++v)
      points.push_back(sphere.positions.row(v) + Eigen::RowVector3d(3.0 * copy, 0, 0));
    for (int f = 0; f < sphere.face_count(); ++f)
      if (copy == 0 || random() % 5 != 0) faces.push_back(sphere.triangles.row(f).array() + base);
  }
  for (int fin = 0; fin < 6; ++fin) {  // a new vertex on an existing face's edge
    const Eigen::RowVector3i face = faces[random() % faces.size()];
    points.push_back(points[face[0]] + Eigen::RowVector3d(0.1, 0.2, 0.3));
    faces.push_back({face[1], face[0], static_cast<int>(points.size()) - 1});
  }
  for (int flat = 0; flat < 3; ++flat) {  // a zero-area face on three collinear new points
    const int first = static_cast<int>(points.size());
    for (int i = 0; i < 3; ++i) points.push_back(Eigen::RowVector3d(10 + flat, i, 0));
    faces.push_back({first, first + 1, first + 2});
  }
  // A sphere touching the first at vertex 0 (its vertex 0 replaced by it).
  const int base = static_cast<int>(points.size());
  for (int v = 0; v < sphere.vertex_count(); ++v)
    points.push_back(2.0 * sphere.positions.row(v) - 3.0 * sphere.positions.row(0));
  for (int f = 0; f < sphere.face_count(); ++f) {
    Eigen::RowVector3i face = sphere.triangles.row(f).array() + base;
    for (int k = 0; k < 3; ++k)
      if (face[k] == base) face[k] = 0;
    faces.push_back(face);
  }
  std::shuffle(faces.begin(), faces.end(), random);
  out.positions.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (size_t v = 0; v < points.size(); ++v) out.positions.row(v) = points[v];
  out.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) out.triangles.row(f) = faces[f];
  return out;
}

void expect_counts(const MeshReport& got, const MeshReport& want, const std::string& name) {
  EXPECT_EQ(got.components, want.components) << name;
  EXPECT_EQ(got.boundary_loops, want.boundary_loops) << name;
  EXPECT_EQ(got.non_manifold_edges, want.non_manifold_edges) << name;
  EXPECT_EQ(got.non_manifold_vertices, want.non_manifold_vertices) << name;
  EXPECT_EQ(got.degenerate_faces, want.degenerate_faces) << name;
  EXPECT_EQ(got.negative_cotan_weights, want.negative_cotan_weights) << name;
}

TEST(MeshReport, EveryCountAgreesWithAPlainReferenceOnSharedAndAwkwardMeshes) {
  std::vector<std::pair<std::string, Mesh>> meshes;
  for (const char* name : {"hand_lowres.obj", "spot_low_resolution.obj", "fandisk.obj"})
    meshes.emplace_back(name, clean_mesh(read_mesh_file(test::test_mesh(name))));
  for (unsigned seed = 1; seed <= 4; ++seed)
    meshes.emplace_back("awkward " + std::to_string(seed), clean_mesh(awkward_mesh(seed)));
  int non_manifold_seen = 0, multi_component_seen = 0;
  for (const auto& [name, mesh] : meshes) {
    const MeshReport want = reference_report(mesh);
    expect_counts(mesh_report(mesh), want, name);
    non_manifold_seen += want.non_manifold_edges > 0 && want.non_manifold_vertices > 0;
    multi_component_seen += want.components > 1 && want.boundary_loops > 1;
  }
  EXPECT_EQ(non_manifold_seen, 4);  // the awkward meshes are what they are meant to be
  EXPECT_EQ(multi_component_seen, 4);
}

// The face passes split into 1 to 7 runs of faces, on meshes whose faces are shuffled (every
// run names vertices all over the mesh and ends anywhere): the same counts as the plain
// reference and the same area, bit for bit, as one run; a run may be empty.
TEST(MeshReport, EverySplitOfTheFacesGivesTheReferenceCounts) {
  std::vector<std::pair<std::string, Mesh>> meshes;
  meshes.emplace_back("awkward 5, subdivided", clean_mesh(awkward_mesh(5, 3)));
  meshes.emplace_back("fandisk.obj", clean_mesh(read_mesh_file(test::test_mesh("fandisk.obj"))));
  Mesh two;  // two faces: more parts than faces
  two.positions.resize(4, 3);
  two.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  two.triangles.resize(2, 3);
  two.triangles << 0, 1, 2, 0, 3, 1;
  meshes.emplace_back("two faces", two);
  for (const auto& [name, mesh] : meshes) {
    const MeshReport want = reference_report(mesh), whole = detail::mesh_report(mesh, {}, 1);
    for (int parts = 1; parts <= 7; ++parts) {
      const MeshReport got = detail::mesh_report(mesh, {}, parts);
      const std::string label = name + ", " + std::to_string(parts) + " parts";
      expect_counts(got, want, label);
      EXPECT_EQ(got.area, whole.area) << label;
    }
  }
}

// A vertex whose faces include two copies of one face (cleaning keeps them): its five corners
// form two fans, one of them through an edge with three faces met after the corners were
// already joined through another edge; a count that lowers the number of fans once per face
// rather than once per join says one fan.
TEST(MeshReport, CountsFansJoinedThroughAnEdgeWithThreeFaces) {
  Eigen::MatrixX3d p(7, 3);
  p << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, -1, 0, 0, 0, -1, 1, 0, -1, -1;
  Eigen::MatrixX3i t(5, 3);
  //  v = 0, w = 1, u = 2, x = 3, y = 4; faces B (0, 5, 6) is a fan of its own.
  t << 0, 1, 3,  // corner 0 at v: edges v-w, v-x
      0, 5, 6,   // corner 1: alone
      0, 2, 4,   // corner 2: edges v-u, v-y
      0, 1, 2,   // corners 3 and 4: the same face twice, edges v-w and v-u
      0, 1, 2;
  Mesh mesh;
  mesh.positions = p;
  mesh.triangles = t;
  const MeshReport want = reference_report(mesh);
  EXPECT_EQ(want.non_manifold_vertices, 1);
  expect_counts(mesh_report(mesh), want, "duplicate face");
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
