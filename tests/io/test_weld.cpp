// Welding on read (clean.h): every format, exact by default, off, or within a tolerance.
#include <gtest/gtest.h>

#include <map>
#include <random>
#include <tuple>

#include "io_support.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/primitives.h"
#include "lapmesh/report.h"

namespace lapmesh {
namespace {

// `welded`'s faces in `reference`'s vertex ids, matched by exact position.
Eigen::MatrixX3i faces_in_ids_of(const Mesh& welded, const Mesh& reference) {
  std::map<std::tuple<double, double, double>, int> id;
  for (int v = 0; v < reference.vertex_count(); ++v)
    id[{reference.positions(v, 0), reference.positions(v, 1), reference.positions(v, 2)}] = v;
  Eigen::MatrixX3i out(welded.face_count(), 3);
  for (int f = 0; f < welded.face_count(); ++f)
    for (int k = 0; k < 3; ++k) {
      const auto p = welded.positions.row(welded.triangles(f, k));
      const auto it = id.find({p(0), p(1), p(2)});
      out(f, k) = it == id.end() ? -1 : it->second;
    }
  return out;
}

Eigen::VectorXd eigenvalues(const Mesh& mesh, int k) {
  SpectrumOptions options;
  options.k = k;
  return compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi, options).eigenvalues;
}

class WeldSplitSpot : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    spot_ = new Mesh(test::clean_test_mesh("spot.obj"));
    spot_values_ = new Eigen::VectorXd(eigenvalues(*spot_, 10));
  }
  static void TearDownTestSuite() {
    delete spot_;
    delete spot_values_;
  }
  static Mesh* spot_;
  static Eigen::VectorXd* spot_values_;
};
Mesh* WeldSplitSpot::spot_ = nullptr;
Eigen::VectorXd* WeldSplitSpot::spot_values_ = nullptr;

TEST_F(WeldSplitSpot, ObjReadsAsSpotWithItsSpectrum) {
  const Mesh& spot = *spot_;
  const Mesh raw = read_mesh(write_mesh(split_corners(spot), MeshFormat::obj), "split.obj");
  ASSERT_EQ(raw.vertex_count(), 3 * spot.face_count());  // 69,186: the split export
  CleaningStats stats;
  const Mesh welded = clean_mesh(raw, &stats);
  EXPECT_EQ(welded.vertex_count(), spot.vertex_count());
  EXPECT_EQ(stats.welded_vertices, 3 * spot.face_count() - spot.vertex_count());
  EXPECT_EQ(stats.removed_unreferenced_vertices, 0);
  EXPECT_EQ(stats.removed_repeated_index_faces, 0);
  EXPECT_EQ(mesh_report(welded, stats).components, 1);
  EXPECT_EQ(faces_in_ids_of(welded, spot), spot.triangles);
  // The input layout's map: corner k of face f was input vertex 3 f + k.
  ASSERT_EQ(welded.input_vertex_ids.size(), raw.vertex_count());
  for (int f = 0; f < welded.face_count(); ++f)
    for (int k = 0; k < 3; ++k)
      ASSERT_EQ(welded.input_vertex_ids[3 * f + k], welded.triangles(f, k));
  const Eigen::VectorXd values = eigenvalues(welded, 10);
  ASSERT_EQ(values.size(), spot_values_->size());
  EXPECT_LE(
      ((values - *spot_values_).cwiseAbs().array() / spot_values_->cwiseAbs().array().max(1e-300))
          .tail(9)
          .maxCoeff(),
      1e-10);
  EXPECT_LE(std::abs(values[0]), 1e-10);
}

TEST_F(WeldSplitSpot, GlbReadsAsSpotWithItsSpectrum) {
  // GLB stores float32: the reference is spot through GLB unsplit.
  const Mesh spot = clean_mesh(read_mesh(write_mesh(*spot_, MeshFormat::glb)));
  const Mesh welded = clean_mesh(read_mesh(write_mesh(split_corners(*spot_), MeshFormat::glb)));
  EXPECT_EQ(welded.vertex_count(), spot.vertex_count());
  EXPECT_EQ(faces_in_ids_of(welded, spot), spot.triangles);
  const Eigen::VectorXd expected = eigenvalues(spot, 10), values = eigenvalues(welded, 10);
  EXPECT_LE(((values - expected).cwiseAbs().array() / expected.cwiseAbs().array().max(1e-300))
                .tail(9)
                .maxCoeff(),
            1e-10);
}

TEST_F(WeldSplitSpot, OffKeepsTheSplit) {
  const Mesh raw = read_mesh(write_mesh(split_corners(*spot_), MeshFormat::obj));
  CleaningStats stats;
  const Mesh kept = clean_mesh(raw, &stats, {WeldOptions::Mode::off, 0});
  EXPECT_EQ(kept.vertex_count(), 3 * spot_->face_count());
  EXPECT_EQ(stats.welded_vertices, 0);
  EXPECT_EQ(mesh_report(kept, stats).components, spot_->face_count());
}

TEST_F(WeldSplitSpot, ToleranceMergesNearlyCoincidentCopies) {
  Mesh jittered = split_corners(*spot_);
  const double diagonal =
      (spot_->positions.colwise().maxCoeff() - spot_->positions.colwise().minCoeff()).norm();
  std::mt19937 random(3);
  std::uniform_real_distribution<double> offset(-1e-9 * diagonal, 1e-9 * diagonal);
  for (int v = 0; v < jittered.vertex_count(); ++v)
    for (int k = 0; k < 3; ++k) jittered.positions(v, k) += offset(random);
  // Exactly, hardly any copy meets another.
  EXPECT_GT(clean_mesh(jittered).vertex_count(), 2 * spot_->vertex_count());
  CleaningStats stats;
  const Mesh welded = clean_mesh(jittered, &stats, {WeldOptions::Mode::tolerance, 1e-7});
  EXPECT_EQ(welded.vertex_count(), spot_->vertex_count());
  EXPECT_EQ(welded.face_count(), spot_->face_count());
  EXPECT_EQ(stats.welded_vertices, jittered.vertex_count() - spot_->vertex_count());
  EXPECT_EQ(mesh_report(welded, stats).components, 1);
  // Each welded vertex is its group's first copy: within the jitter of spot's vertex.
  for (int f = 0; f < welded.face_count(); ++f)
    for (int k = 0; k < 3; ++k)
      ASSERT_LE((welded.positions.row(welded.triangles(f, k)) -
                 spot_->positions.row(spot_->triangles(f, k)))
                    .norm(),
                2e-9 * diagonal);
  // Deterministic: the same input gives the same bytes.
  const Mesh again = clean_mesh(jittered, nullptr, {WeldOptions::Mode::tolerance, 1e-7});
  EXPECT_EQ(again.positions, welded.positions);
  EXPECT_EQ(again.triangles, welded.triangles);
}

TEST(Weld, FacesMadeDegenerateAreDroppedAndCounted) {
  Mesh mesh;
  mesh.positions.resize(5, 3);
  mesh.positions << 0, 0, 0, 1, 0, 0, -0.0, 0, 0, 0, 1, 0, 7, 7, 7;  // 2 is 0; 4 is unused
  mesh.triangles.resize(2, 3);
  mesh.triangles << 0, 1, 2, 2, 1, 3;
  CleaningStats stats;
  const Mesh out = clean_mesh(mesh, &stats);
  EXPECT_EQ(out.vertex_count(), 3);
  ASSERT_EQ(out.face_count(), 1);
  EXPECT_EQ(out.triangles.row(0), Eigen::RowVector3i(0, 1, 2));  // vertex 3 is now 2
  EXPECT_EQ(stats.welded_vertices, 1);
  EXPECT_EQ(stats.removed_repeated_index_faces, 1);
  EXPECT_EQ(stats.removed_unreferenced_vertices, 1);
  EXPECT_EQ(out.input_vertex_ids,
            Eigen::VectorXi((Eigen::VectorXi(5) << 0, 1, 0, 2, -1).finished()));
  const Mesh off = clean_mesh(mesh, &stats, {WeldOptions::Mode::off, 0});
  EXPECT_EQ(off.vertex_count(), 4);
  EXPECT_EQ(off.face_count(), 2);
}

// clean_mesh of a mesh it may take (an rvalue) gives what it gives for a copy: the input's own
// vertex arrays when every vertex stays (colours and normals kept only with one a vertex), its
// own faces, renumbered in place, when every face stays, cleaned copies otherwise.
TEST(Clean, AMovedMeshIsCleanedAsACopyIs) {
  const Mesh sphere = icosphere(3);
  Mesh whole = sphere;
  whole.colors = Eigen::MatrixX3d::Constant(whole.vertex_count(), 3, 0.5);
  whole.normals.resize(1, 3);  // not one a vertex: dropped
  Mesh welds = split_corners(sphere);
  welds.colors = Eigen::MatrixX3d::Random(welds.vertex_count(), 3);
  Mesh unused = sphere;
  unused.positions.conservativeResize(unused.vertex_count() + 1, 3);
  unused.positions.bottomRows(1).setConstant(9);
  Mesh dropped = welds;  // a face of three copies of one position: dropped once welded
  dropped.positions.row(dropped.triangles(7, 1)) = dropped.positions.row(dropped.triangles(7, 0));
  dropped.positions.row(dropped.triangles(7, 2)) = dropped.positions.row(dropped.triangles(7, 0));
  struct Case {
    const Mesh* mesh;
    bool vertices_taken, faces_taken;
  };
  for (const Case& c : {Case{&whole, true, true}, Case{&welds, false, true},
                        Case{&unused, false, true}, Case{&dropped, false, false}}) {
    CleaningStats copied_stats, moved_stats;
    const Mesh copied = clean_mesh(*c.mesh, &copied_stats);
    Mesh input = *c.mesh;
    const double* positions = input.positions.data();
    const int* triangles = input.triangles.data();
    const Mesh moved = clean_mesh(std::move(input), &moved_stats);
    EXPECT_EQ(moved.positions, copied.positions);
    EXPECT_EQ(moved.triangles, copied.triangles);
    EXPECT_EQ(moved.colors, copied.colors);
    EXPECT_EQ(moved.normals.rows(), copied.normals.rows());
    EXPECT_EQ(moved.input_vertex_ids, copied.input_vertex_ids);
    EXPECT_EQ(moved.layout, copied.layout);
    EXPECT_EQ(moved_stats.welded_vertices, copied_stats.welded_vertices);
    EXPECT_EQ(moved_stats.removed_unreferenced_vertices,
              copied_stats.removed_unreferenced_vertices);
    EXPECT_EQ(moved_stats.removed_repeated_index_faces, copied_stats.removed_repeated_index_faces);
    EXPECT_EQ(moved.positions.data() == positions, c.vertices_taken);
    EXPECT_EQ(moved.triangles.data() == triangles, c.faces_taken);
  }
  EXPECT_EQ(clean_mesh(Mesh(whole)).normals.rows(), 0);
  CleaningStats stats;
  clean_mesh(Mesh(dropped), &stats);
  EXPECT_EQ(stats.removed_repeated_index_faces, 1);
}

// The exact weld's table is sized for a surface (about half as many positions as triangles) and
// doubles when there are more: a soup of 1,000 separate triangles (3,000 positions for 2,000
// faces), every triangle written twice, and grid points (coordinates that differ only in their
// top bits) all weld to their first copy.
TEST(Weld, ExactWeldOfMorePositionsThanASurfaceHas) {
  const int triangles = 1000, copies = 2, n = 3 * triangles * copies;
  Mesh mesh;
  mesh.positions.resize(n, 3);
  mesh.triangles.resize(triangles * copies, 3);
  for (int c = 0; c < copies; ++c)
    for (int t = 0; t < triangles; ++t)
      for (int k = 0; k < 3; ++k) {
        const int v = 3 * triangles * c + 3 * t + k;
        mesh.positions.row(v) << 4 * (t % 10) + (k == 1), 4 * ((t / 10) % 10) + (k == 2),
            4 * (t / 100);
        mesh.triangles(triangles * c + t, k) = v;
      }
  const Eigen::VectorXi target = weld_targets(mesh, {});
  for (int v = 0; v < n; ++v) ASSERT_EQ(target[v], v % (3 * triangles)) << v;
  const Mesh out = clean_mesh(mesh);
  EXPECT_EQ(out.vertex_count(), 3 * triangles);
}

// Only the vertices a face uses weld, each to the lowest used vertex at its position; unused
// vertices stay themselves and take no used one. Against a map of positions, where the first
// repeated position comes before any unused vertex, after one (whose position a later used
// vertex shares, or not), or never (unused vertices but every position distinct).
TEST(Weld, ExactWeldTakesOnlyUsedVerticesWhereverTheFirstRepeatIs) {
  std::mt19937 random(11);
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 200, distinct = trial % 4 == 3 ? n : 60, unused_from = trial % 4 == 0 ? 150 : 0;
    Mesh mesh;
    mesh.positions.resize(n, 3);
    for (int v = 0; v < n; ++v) {
      const int point = distinct == n ? v : static_cast<int>(random() % distinct);
      mesh.positions.row(v) << point % 5, (point / 5) % 4, point / 20;
    }
    std::vector<char> used(n, 0);
    std::vector<int> corners;
    for (int v = 0; v < n; ++v)
      if (v < unused_from || random() % 3 != 0) {
        used[v] = 1;
        corners.push_back(v);
      }
    while (corners.size() % 3 != 0) corners.push_back(corners.back());
    mesh.triangles.resize(static_cast<Eigen::Index>(corners.size() / 3), 3);
    for (size_t i = 0; i < corners.size(); ++i) mesh.triangles(i / 3, i % 3) = corners[i];
    std::map<std::tuple<double, double, double>, int> first_used;
    const Eigen::VectorXi target = weld_targets(mesh, {});
    int welded = 0;
    for (int v = 0; v < n; ++v) {
      const std::tuple key{mesh.positions(v, 0), mesh.positions(v, 1), mesh.positions(v, 2)};
      const int expected = used[v] ? first_used.emplace(key, v).first->second : v;
      ASSERT_EQ(target[v], expected) << "trial " << trial << ", vertex " << v;
      welded += expected != v;
    }
    if (distinct < n) {
      EXPECT_GT(welded, 50) << trial;  // the trial welds something
    }
  }
  // The first repeat is at an unused vertex (3, at 0's position) after used ones only.
  Mesh mesh;
  mesh.positions.resize(7, 3);
  mesh.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 5, 5, 5, 5, 5, 5;
  mesh.triangles.resize(2, 3);
  mesh.triangles << 0, 1, 2, 4, 6, 1;  // 3 and 5 unused
  EXPECT_EQ(weld_targets(mesh, {}),
            Eigen::VectorXi((Eigen::VectorXi(7) << 0, 1, 2, 3, 0, 5, 6).finished()));
}

// The grid hash against every pair: groups of near points, chained transitively, each mapped to
// its lowest id.
TEST(Weld, ToleranceEqualsTheBruteForceUnionOfNearPairs) {
  std::mt19937 random(5);
  std::uniform_real_distribution<double> unit(0, 1), jitter(-1e-3, 1e-3);
  Mesh mesh;
  mesh.positions.resize(1500, 3);
  for (int v = 0; v < 1500; ++v)
    for (int k = 0; k < 3; ++k)
      mesh.positions(v, k) = v % 3 == 0 ? unit(random) : mesh.positions(v - 1, k) + jitter(random);
  mesh.triangles.resize(500, 3);
  for (int f = 0; f < 500; ++f) mesh.triangles.row(f) << 3 * f, 3 * f + 1, 3 * f + 2;
  const double diagonal =
      (mesh.positions.colwise().maxCoeff() - mesh.positions.colwise().minCoeff()).norm();
  for (const double relative : {1e-3, 3e-3, 1e-2}) {
    const double tolerance = relative * diagonal;
    std::vector<int> root(1500);
    for (int v = 0; v < 1500; ++v) root[v] = v;
    for (bool changed = true; changed;) {  // propagate the lowest id along near pairs
      changed = false;
      for (int u = 0; u < 1500; ++u)
        for (int v = u + 1; v < 1500; ++v)
          if ((mesh.positions.row(u) - mesh.positions.row(v)).norm() <= tolerance &&
              root[u] != root[v]) {
            root[u] = root[v] = std::min(root[u], root[v]);
            changed = true;
          }
    }
    const Eigen::VectorXi target = weld_targets(mesh, {WeldOptions::Mode::tolerance, relative});
    int merged = 0;
    for (int v = 0; v < 1500; ++v) {
      ASSERT_EQ(target[v], root[v]) << "vertex " << v << ", tolerance " << relative;
      merged += target[v] != v;
    }
    EXPECT_GT(merged, 100) << relative;  // the test welds something
  }
}

TEST(Weld, EveryReadableFormatIsWelded) {
  const Mesh hand = test::clean_test_mesh("hand_lowres.obj");
  for (MeshFormat format : {MeshFormat::obj, MeshFormat::ply, MeshFormat::off, MeshFormat::stl,
                            MeshFormat::glb, MeshFormat::drc}) {
    const Mesh back = clean_mesh(read_mesh(write_mesh(split_corners(hand), format)));
    EXPECT_EQ(back.vertex_count(), hand.vertex_count()) << to_string(format);
    EXPECT_EQ(back.face_count(), hand.face_count()) << to_string(format);
  }
}

}  // namespace
}  // namespace lapmesh
