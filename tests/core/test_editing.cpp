#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <random>

#include <Eigen/Dense>

#include "lapmesh/arap.h"
#include "lapmesh/clean.h"
#include "lapmesh/editing.h"
#include "lapmesh/error.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/primitives.h"
#include "support.h"

namespace lapmesh {
namespace {

using test::max_distance;

Eigen::MatrixX3d rows_of(const Eigen::MatrixX3d& positions, const std::vector<int>& ids) {
  Eigen::MatrixX3d out(static_cast<Eigen::Index>(ids.size()), 3);
  for (size_t i = 0; i < ids.size(); ++i)
    out.row(static_cast<Eigen::Index>(i)) = positions.row(ids[i]);
  return out;
}

std::vector<int> all_vertices(const Mesh& mesh) {
  std::vector<int> ids(mesh.vertex_count());
  for (int v = 0; v < mesh.vertex_count(); ++v) ids[v] = v;
  return ids;
}

// The mesh and a copy of it moved 3 along x, as one mesh of two components (the copy's ids
// follow the original's).
Mesh with_shifted_copy(const Mesh& mesh) {
  Mesh two = mesh;
  two.positions.conservativeResize(2 * mesh.vertex_count(), 3);
  two.positions.bottomRows(mesh.vertex_count()) =
      mesh.positions.rowwise() + Eigen::RowVector3d(3, 0, 0);
  two.triangles.conservativeResize(2 * mesh.face_count(), 3);
  two.triangles.bottomRows(mesh.face_count()) = mesh.triangles.array() + mesh.vertex_count();
  return two;
}

// The stated energy, computed here from the operators alone: sum over ROI of
// |(L x)_i - (L x0)_i|^2 / M_ii (M = I for the graph Laplacian).
double editing_energy(const Mesh& mesh, LaplacianKind kind, const std::vector<int>& roi,
                      const Eigen::MatrixX3d& x) {
  const Eigen::SparseMatrix<double> L = laplacian(kind, mesh.positions, mesh.triangles);
  const Eigen::VectorXd area = kind == LaplacianKind::cotan
                                   ? vertex_areas(MassKind::voronoi, mesh.positions, mesh.triangles)
                                   : Eigen::VectorXd::Ones(mesh.vertex_count());
  const Eigen::MatrixX3d residual = L * (x - mesh.positions);
  double energy = 0;
  for (int i : roi) energy += residual.row(i).squaredNorm() / area[i];
  return energy;
}

// A patch on a small sphere: ROI around vertex 0, two anchors and two handles inside it.
struct SphereCase {
  Mesh mesh = icosphere(2);
  EditRegion region;
  Eigen::MatrixX3d targets;
  SphereCase() {
    region.roi = vertices_within_distance(mesh, 0, 1.0);
    region.handles = {0, region.roi[region.roi.size() / 2]};
    region.anchors = {region.roi[1], region.roi[region.roi.size() - 2]};
    targets = rows_of(mesh.positions, region.handles);
    targets.row(0) += Eigen::RowVector3d(0.1, 0.3, -0.2);
    targets.row(1) += Eigen::RowVector3d(-0.2, 0.05, 0.1);
  }

  // Handles at their targets and anchors at rest, exactly; nothing outside the ROI moves; and the
  // free vertices did follow the handles.
  void expect_constraints_met(const Eigen::MatrixX3d& x) const {
    EXPECT_EQ(rows_of(x, region.handles), targets);
    EXPECT_EQ(rows_of(x, region.anchors), rows_of(mesh.positions, region.anchors));
    int moved = 0;
    for (int v = 0; v < mesh.vertex_count(); ++v) {
      const bool in_roi = std::binary_search(region.roi.begin(), region.roi.end(), v);
      if (!in_roi) {
        EXPECT_EQ(x.row(v), mesh.positions.row(v)) << v;
      }
      if (in_roi && (x.row(v) - mesh.positions.row(v)).norm() > 1e-3) ++moved;
    }
    EXPECT_GT(moved, 10);
  }
};

TEST(Editing, ZeroHandleDisplacementReturnsTheOriginal) {
  const Mesh mesh = test::clean_test_mesh("spot_low_resolution.obj");
  EditRegion region;
  region.roi = vertices_within_distance(mesh, 261, 0.4);
  region.handles = {261};
  for (LaplacianKind kind : {LaplacianKind::cotan, LaplacianKind::graph}) {
    const LaplacianEditor editor(mesh, kind, region);
    EXPECT_LT(max_distance(editor.solve(rows_of(mesh.positions, {261})), mesh.positions), 1e-10);
  }
}

TEST(Editing, ConstraintsAreMetExactlyAndTheOutsideNeverMoves) {
  const SphereCase c;
  for (LaplacianKind kind : {LaplacianKind::cotan, LaplacianKind::graph})
    c.expect_constraints_met(LaplacianEditor(c.mesh, kind, c.region).solve(c.targets));
}

// Anchors are held at rest by definition, so "moving the anchors too" means making them
// handles: with the ROI the whole mesh, every constrained vertex is a handle here.
TEST(Editing, TranslatingEveryConstraintTranslatesTheRoi) {
  const Mesh mesh = planar_grid(12, 12, 0.3);
  EditRegion region;
  region.roi = all_vertices(mesh);
  region.handles = {0, 20, 77, 150};
  const Eigen::RowVector3d shift(0.3, -0.7, 0.25);
  const Eigen::MatrixX3d targets = rows_of(mesh.positions, region.handles).rowwise() + shift;
  for (LaplacianKind kind : {LaplacianKind::cotan, LaplacianKind::graph}) {
    const Eigen::MatrixX3d x = LaplacianEditor(mesh, kind, region).solve(targets);
    EXPECT_LT(max_distance(x, mesh.positions.rowwise() + shift), 1e-10);
  }
}

TEST(Editing, LinearResultIsTheMinimiserOfTheStatedEnergy) {
  const SphereCase c;
  std::vector<int> free;
  for (int v : c.region.roi)
    if (std::find(c.region.anchors.begin(), c.region.anchors.end(), v) == c.region.anchors.end() &&
        std::find(c.region.handles.begin(), c.region.handles.end(), v) == c.region.handles.end())
      free.push_back(v);
  for (LaplacianKind kind : {LaplacianKind::cotan, LaplacianKind::graph}) {
    const Eigen::MatrixX3d x = LaplacianEditor(c.mesh, kind, c.region).solve(c.targets);

    // Dense least squares of the same energy in absolute coordinates, by QR.
    const Eigen::MatrixXd L = Eigen::MatrixXd(laplacian(kind, c.mesh.positions, c.mesh.triangles));
    const Eigen::VectorXd area =
        kind == LaplacianKind::cotan
            ? vertex_areas(MassKind::voronoi, c.mesh.positions, c.mesh.triangles)
            : Eigen::VectorXd::Ones(c.mesh.vertex_count());
    Eigen::MatrixX3d fixed = c.mesh.positions;
    for (size_t i = 0; i < c.region.handles.size(); ++i)
      fixed.row(c.region.handles[i]) = c.targets.row(static_cast<Eigen::Index>(i));
    for (int v : free) fixed.row(v).setZero();
    const Eigen::MatrixX3d delta = L * c.mesh.positions;
    const Eigen::MatrixX3d fixed_part = L * fixed;
    Eigen::MatrixXd A(c.region.roi.size(), free.size());
    Eigen::MatrixXd b(c.region.roi.size(), 3);
    for (size_t r = 0; r < c.region.roi.size(); ++r) {
      const int i = c.region.roi[r];
      const double s = 1.0 / std::sqrt(area[i]);
      for (size_t f = 0; f < free.size(); ++f) A(r, f) = s * L(i, free[f]);
      b.row(r) = s * (delta.row(i) - fixed_part.row(i));
    }
    const Eigen::MatrixXd dense = A.colPivHouseholderQr().solve(b);
    EXPECT_LT(max_distance(rows_of(x, free), dense), 1e-9) << to_string(kind);

    const double energy = editing_energy(c.mesh, kind, c.region.roi, x);
    EXPECT_GT(energy, 1e-4);
    std::mt19937 random(7);
    std::normal_distribution<double> normal(0.0, 1e-3);
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::MatrixX3d y = x;
      for (int v : free)
        for (int k = 0; k < 3; ++k) y(v, k) += normal(random);
      EXPECT_GT(editing_energy(c.mesh, kind, c.region.roi, y), energy);
    }
  }
}

TEST(Editing, LinearResultMatchesTheSharedReference) {
  const nlohmann::json& reference = test::reference_json()["editing.spot_low_resolution"];
  ASSERT_EQ(reference["laplacian"], "cotan");
  ASSERT_EQ(reference["mass"], "voronoi");
  const Mesh mesh = test::clean_test_mesh("spot_low_resolution.obj");
  EditRegion region;
  region.roi = reference["roi"].get<std::vector<int>>();
  region.handles = {reference["handle"].get<int>()};
  const auto target = reference["target"].get<std::vector<double>>();
  const auto expected = reference["result_positions"].get<std::vector<std::vector<double>>>();
  ASSERT_EQ(expected.size(), static_cast<size_t>(mesh.vertex_count()));

  const Eigen::MatrixX3d x = LaplacianEditor(mesh, LaplacianKind::cotan, region)
                                 .solve(Eigen::RowVector3d(target[0], target[1], target[2]));
  double deviation = 0, edit = 0;
  for (int v = 0; v < mesh.vertex_count(); ++v) {
    const Eigen::RowVector3d e(expected[v][0], expected[v][1], expected[v][2]);
    deviation = std::max(deviation, (x.row(v) - e).norm());
    edit = std::max(edit, (e - mesh.positions.row(v)).norm());
  }
  EXPECT_GT(edit, 0.1);  // the reference case is a real edit
  EXPECT_LT(deviation, 1e-9);
}

TEST(Editing, GeodesicRoiFollowsEdgePaths) {
  const Mesh mesh = planar_grid(10, 10);  // spacing 0.1
  const int center = 5 * 11 + 5;
  EXPECT_EQ(vertices_within_distance(mesh, center, 0.0), std::vector<int>{center});
  // Along edges, the 4 axis neighbours are 0.1 away and the diagonal ones sqrt(2) * 0.1.
  EXPECT_EQ(vertices_within_distance(mesh, center, 0.1).size(), 5u);
  const std::vector<int> roi = vertices_within_distance(mesh, center, 0.25);
  for (int v : roi)
    EXPECT_LE((mesh.positions.row(v) - mesh.positions.row(center)).norm(), 0.25 + 1e-12);
  EXPECT_TRUE(std::find(roi.begin(), roi.end(), center + 2) != roi.end());
  EXPECT_TRUE(std::find(roi.begin(), roi.end(), center + 3) == roi.end());
  EXPECT_EQ(vertices_within_distance(mesh, center, 10.0).size(), 121u);
}

TEST(Editing, StretchPresetMovesTheHighestVertexByRateTimesExtent) {
  const Mesh mesh = test::clean_test_mesh("spot_low_resolution.obj");
  const StretchSetup setup = stretch_setup(mesh, 1, 0.5);
  const double low = mesh.positions.col(1).minCoeff(), high = mesh.positions.col(1).maxCoeff();
  ASSERT_EQ(setup.region.handles.size(), 1u);
  EXPECT_EQ(mesh.positions(setup.region.anchors[0], 1), low);
  EXPECT_EQ(mesh.positions(setup.region.handles[0], 1), high);
  EXPECT_DOUBLE_EQ(setup.handle_targets(0, 1), high + 0.5 * (high - low));
  EXPECT_EQ(setup.region.roi.size(), static_cast<size_t>(mesh.vertex_count()));
  const Eigen::MatrixX3d x =
      LaplacianEditor(mesh, LaplacianKind::cotan, setup.region).solve(setup.handle_targets);
  EXPECT_GT(x.col(1).maxCoeff() - x.col(1).minCoeff(), 1.4 * (high - low));
}

void expect_parameter_error(const std::function<void()>& run, const std::string& message) {
  try {
    run();
    ADD_FAILURE() << "no error; expected: " << message;
  } catch (const ParameterError& e) {
    EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
  }
}

TEST(Editing, BadInputIsAClearParameterError) {
  const SphereCase c;
  auto editor_with = [&](EditRegion region) {
    return [&c, region] { LaplacianEditor(c.mesh, LaplacianKind::cotan, region); };
  };
  EditRegion r = c.region;
  Eigen::Index antipode;
  const Eigen::VectorXd along_vertex_0 = c.mesh.positions * c.mesh.positions.row(0).transpose();
  along_vertex_0.minCoeff(&antipode);
  r.handles.push_back(static_cast<int>(antipode));
  expect_parameter_error(editor_with(r), "is outside the ROI");
  r = c.region;
  r.roi.clear();
  expect_parameter_error(editor_with(r), "the ROI is empty");
  r = c.region;
  r.roi.push_back(100000);
  expect_parameter_error(editor_with(r),
                         "ROI vertex 100000 does not exist (the mesh has 162 vertices)");
  r = c.region;
  r.anchors.push_back(-1);
  expect_parameter_error(editor_with(r), "anchor vertex -1 does not exist");
  r = c.region;
  r.anchors.push_back(r.handles[0]);
  expect_parameter_error(editor_with(r), "is both a handle and an anchor");
  r = c.region;
  r.handles.push_back(r.handles[0]);
  expect_parameter_error(editor_with(r), "is given twice");
  r = c.region;
  r.handles.clear();
  expect_parameter_error(editor_with(r), "at least one handle");

  const LaplacianEditor editor(c.mesh, LaplacianKind::cotan, c.region);
  Eigen::MatrixX3d targets = c.targets;
  targets(1, 2) = std::numeric_limits<double>::quiet_NaN();
  expect_parameter_error([&] { editor.solve(targets); },
                         "handle target 1 is not a finite position");
  expect_parameter_error([&] { editor.solve(c.targets.topRows(1)); },
                         "expected 2 handle target(s), got 1");

  // Two spheres, the ROI covering all of the second with no constraint there: it could float.
  const Mesh two = with_shifted_copy(c.mesh);
  EditRegion floating = c.region;
  floating.roi = all_vertices(two);
  expect_parameter_error([&] { LaplacianEditor(two, LaplacianKind::cotan, floating); },
                         "containing vertex 162 lies entirely in the ROI with no anchor or handle");

  expect_parameter_error([&] { vertices_within_distance(c.mesh, 0, -1.0); }, "ROI radius");
  expect_parameter_error([&] { vertices_within_distance(c.mesh, 162, 1.0); },
                         "ROI center vertex 162");
  expect_parameter_error([&] { stretch_setup(planar_grid(2, 2), 2, 1.0); },
                         "flat along the stretch axis");
}

TEST(Arap, ZeroHandleDisplacementReturnsTheOriginal) {
  const Mesh mesh = test::clean_test_mesh("spot_low_resolution.obj");
  EditRegion region;
  region.roi = vertices_within_distance(mesh, 261, 0.4);
  region.handles = {261};
  ArapEditor editor(mesh, region);
  const ArapResult result = editor.solve(rows_of(mesh.positions, {261}));
  EXPECT_LT(max_distance(result.positions, mesh.positions), 1e-10);
  EXPECT_TRUE(result.converged);
  EXPECT_LT(result.energies.front(), 1e-20);
}

TEST(Arap, ARaisedCancelFlagStopsTheSolve) {
  const SphereCase c;
  ArapEditor editor(c.mesh, c.region);
  std::atomic<bool> cancel{true};
  ArapOptions options;
  options.cancel = &cancel;
  EXPECT_THROW(editor.solve(c.targets, options), Cancelled);
  cancel = false;
  EXPECT_GT(editor.solve(c.targets, options).iterations, 0);
}

TEST(Arap, ConstraintsAreMetExactlyAndTheOutsideNeverMoves) {
  const SphereCase c;
  c.expect_constraints_met(ArapEditor(c.mesh, c.region).solve(c.targets).positions);
}

TEST(Arap, TranslatingEveryConstraintTranslatesTheRoi) {
  const Mesh mesh = planar_grid(12, 12, 0.3);
  EditRegion region;
  region.roi = all_vertices(mesh);
  region.handles = {0, 20, 77, 150};
  const Eigen::RowVector3d shift(0.3, -0.7, 0.25);
  ArapEditor editor(mesh, region);
  const ArapResult result = editor.solve(rows_of(mesh.positions, region.handles).rowwise() + shift);
  EXPECT_LT(max_distance(result.positions, mesh.positions.rowwise() + shift), 1e-10);
  EXPECT_TRUE(result.converged);
}

// Both ends of spot held by handles and rotated rigidly by 60 degrees: the exact answer is the
// rotated mesh. Linear editing keeps the unrotated Laplacian coordinates and so shears the
// middle (its known failure); ARAP recovers the rotation.
TEST(Arap, RigidlyRotatedConstraintsGiveTheRotatedShapeUnlikeLinearEditing) {
  const Mesh mesh = test::clean_test_mesh("spot_low_resolution.obj");
  const double low = mesh.positions.col(1).minCoeff(), high = mesh.positions.col(1).maxCoeff();
  EditRegion region;
  region.roi = all_vertices(mesh);
  for (int v = 0; v < mesh.vertex_count(); ++v)
    if (mesh.positions(v, 1) < low + 0.2 * (high - low) ||
        mesh.positions(v, 1) > high - 0.2 * (high - low))
      region.handles.push_back(v);
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(M_PI / 3, Eigen::Vector3d(1, 0.5, 0.2).normalized()).toRotationMatrix();
  const Eigen::MatrixX3d rotated = mesh.positions * rotation.transpose();
  const Eigen::MatrixX3d targets = rows_of(rotated, region.handles);
  const double diagonal =
      (mesh.positions.colwise().maxCoeff() - mesh.positions.colwise().minCoeff()).norm();

  const double linear_error =
      max_distance(LaplacianEditor(mesh, LaplacianKind::cotan, region).solve(targets), rotated) /
      diagonal;
  ArapEditor arap(mesh, region);
  const ArapResult result = arap.solve(targets, {200, 1e-7});
  const double arap_error = max_distance(result.positions, rotated) / diagonal;
  EXPECT_GT(linear_error, 0.05);
  EXPECT_LT(arap_error, 1e-5);
  EXPECT_LT(result.energies.back(), 1e-6 * result.energies.front());
}

TEST(Arap, EnergyDecreasesMonotonicallyAndTheWarmStartContinues) {
  const SphereCase c;
  ArapEditor editor(c.mesh, c.region);
  const ArapResult first = editor.solve(c.targets, {25, 0.0});
  ASSERT_EQ(first.energies.size(), 25u);
  for (size_t k = 1; k < first.energies.size(); ++k)
    EXPECT_LE(first.energies[k], first.energies[k - 1] * (1 + 1e-12)) << k;
  EXPECT_LT(first.energies.back(), 0.97 * first.energies.front());
  // The next frame with the same targets starts where the last one stopped.
  const ArapResult second = editor.solve(c.targets, {5, 0.0});
  EXPECT_LE(second.energies.front(), first.energies.back() * (1 + 1e-12));
  for (size_t k = 1; k < second.energies.size(); ++k)
    EXPECT_LE(second.energies[k], second.energies[k - 1] * (1 + 1e-12)) << k;
}

// The ARAP energy of `x` computed here from its definition (arap.h): floored cotangent weights,
// each cell's best rotation from a full SVD, every vertex's cell.
double arap_energy(const Mesh& mesh, const Eigen::MatrixX3d& x) {
  Eigen::SparseMatrix<double> W = cotan_laplacian(mesh.positions, mesh.triangles);
  double total = 0;
  long count = 0;
  for (int k = 0; k < W.outerSize(); ++k)
    for (Eigen::SparseMatrix<double>::InnerIterator it(W, k); it; ++it)
      if (it.row() != it.col()) total += std::abs(it.value()), ++count;
  const double floor = 1e-4 * total / static_cast<double>(count);
  double energy = 0;
  for (int i = 0; i < W.outerSize(); ++i) {
    std::vector<std::pair<double, int>> edges;
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (Eigen::SparseMatrix<double>::InnerIterator it(W, i); it; ++it) {
      const int j = static_cast<int>(it.row());
      if (j == i) continue;
      edges.emplace_back(std::max(-it.value(), floor), j);
      covariance += edges.back().first *
                    (mesh.positions.row(i) - mesh.positions.row(j)).transpose() *
                    (x.row(i) - x.row(j));
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                                Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d U = svd.matrixU();
    if ((svd.matrixV() * U.transpose()).determinant() < 0) U.col(2) = -U.col(2);
    const Eigen::Matrix3d R = svd.matrixV() * U.transpose();
    for (const auto& [w, j] : edges)
      energy += w * ((x.row(i) - x.row(j)).transpose() -
                     R * (mesh.positions.row(i) - mesh.positions.row(j)).transpose())
                        .squaredNorm();
  }
  return energy;
}

// Each iteration's reported energy is the energy of the positions it leaves, accelerated or not
// (the solver reads it off the one local step it runs per iteration).
TEST(Arap, EachReportedEnergyIsTheEnergyOfThePositionsReturned) {
  const Mesh mesh = test::clean_test_mesh("spot_low_resolution.obj");
  const double low = mesh.positions.col(1).minCoeff(), high = mesh.positions.col(1).maxCoeff();
  EditRegion region;
  region.roi = all_vertices(mesh);
  std::vector<int> top;
  for (int v = 0; v < mesh.vertex_count(); ++v)
    if (mesh.positions(v, 1) < low + 0.15 * (high - low))
      region.anchors.push_back(v);
    else if (mesh.positions(v, 1) > high - 0.15 * (high - low))
      top.push_back(v);
  region.handles = top;
  // The top turned by 50 degrees about the vertical axis and pushed sideways: a twist and a bend.
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(50.0 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::RowVector3d centre = rows_of(mesh.positions, top).colwise().mean();
  const Eigen::RowVector3d moved_centre = centre + Eigen::RowVector3d(0.1 * (high - low), 0, 0);
  const Eigen::MatrixX3d targets =
      ((rows_of(mesh.positions, top).rowwise() - centre) * turn.transpose()).rowwise() +
      moved_centre;
  const ArapEditor editor(mesh, region);
  for (int k = 1; k <= 8; ++k) {
    const ArapResult result = editor.solve(targets, {k, 0.0}, nullptr);
    ASSERT_EQ(result.iterations, k);
    const double expected = arap_energy(mesh, result.positions);
    EXPECT_NEAR(result.energies.back(), expected, 1e-10 * expected) << k;
  }
  // The acceleration took part: plain steps end elsewhere.
  EXPECT_GT(max_distance(editor.solve(targets, {8, 0.0}, nullptr).positions,
                         editor.solve(targets, {8, 0.0, 0}, nullptr).positions),
            1e-4 * (high - low));
}

// The local step, the right-hand side and the acceleration's long vectors are split over OpenMP
// threads; every sum over them is taken in a fixed order, so the answer is the same bit for bit
// for any thread count.
TEST(Arap, TheAnswerDoesNotDependOnTheThreadCount) {
  const Mesh mesh = test::clean_test_mesh("spot.obj");  // large enough for the parallel loops
  const double low = mesh.positions.col(1).minCoeff(), high = mesh.positions.col(1).maxCoeff();
  EditRegion region;
  region.roi = all_vertices(mesh);
  for (int v = 0; v < mesh.vertex_count(); ++v)
    if (mesh.positions(v, 1) < low + 0.1 * (high - low))
      region.anchors.push_back(v);
    else if (mesh.positions(v, 1) > high - 0.1 * (high - low))
      region.handles.push_back(v);
  const Eigen::MatrixX3d targets = rows_of(mesh.positions, region.handles).rowwise() +
                                   Eigen::RowVector3d(0.2 * (high - low), 0, 0);
  const ArapEditor editor(mesh, region);
  std::vector<ArapResult> results;
  for (int threads : {1, 2, 3, 0}) {
    ArapOptions options{6, 0.0};
    options.threads = threads;
    results.push_back(editor.solve(targets, options, nullptr));
  }
  for (size_t k = 1; k < results.size(); ++k) {
    EXPECT_EQ(results[k].energies, results[0].energies) << k;
    EXPECT_EQ(results[k].positions, results[0].positions) << k;
  }
}

// A solve from the rest state depends on its request only, whatever the session solved before;
// an explicit warm start carries a drag from frame to frame like the session's own one.
TEST(Arap, SolvesFromRestAreIndependentOfEarlierSolves) {
  const SphereCase c;
  const ArapEditor editor(c.mesh, c.region);
  const ArapOptions options{4, 0.0};
  Eigen::MatrixX3d other = c.targets;
  other.row(0) += Eigen::RowVector3d(0.3, -0.2, 0.1);
  const ArapResult first = editor.solve(c.targets, options, nullptr);
  ArapWarmStart elsewhere;
  editor.solve(other, options, &elsewhere);
  editor.solve(other, options, &elsewhere);
  const ArapResult again = editor.solve(c.targets, options, nullptr);
  EXPECT_EQ(again.positions, first.positions);
  ArapWarmStart fresh;
  EXPECT_EQ(editor.solve(c.targets, options, &fresh).positions, first.positions);

  // Continuing from the state left behind goes on lowering the energy; with plain local-global
  // steps (no acceleration history to lose between frames) exactly as one longer solve does.
  const ArapResult next = editor.solve(c.targets, options, &fresh);
  EXPECT_LE(next.energies.front(), first.energies.back() * (1 + 1e-12));
  const ArapOptions plain{4, 0.0, 0};
  ArapWarmStart frames;
  editor.solve(c.targets, plain, &frames);
  const ArapResult continued = editor.solve(c.targets, plain, &frames);
  const ArapResult longer = editor.solve(c.targets, {8, 0.0, 0}, nullptr);
  EXPECT_LT(max_distance(continued.positions, longer.positions), 1e-9);

  ArapWarmStart wrong;
  wrong.rotations.resize(3, Eigen::Matrix3d::Identity());
  expect_parameter_error([&] { editor.solve(c.targets, options, &wrong); },
                         "another editing session");
}

// Issue 11 item 15: the whole of spot (11.5k vertices) as ROI, 12 spread-out handles (farthest
// point samples) moved by one rigid rotation of 34 degrees. That motion has zero ARAP energy, so
// the exact answer is the rotated mesh, and the default options must get there to 1e-3 of the
// bounding-box diagonal in one solve from rest.
TEST(Arap, DefaultOptionsConvergeToARigidRotationOfTheWholeMesh) {
  const Mesh mesh = test::clean_test_mesh("spot.obj");
  EditRegion region;
  region.roi = all_vertices(mesh);
  std::vector<double> nearest(mesh.vertex_count(), std::numeric_limits<double>::infinity());
  int next = 0;
  for (int h = 0; h < 12; ++h) {
    region.handles.push_back(next);
    for (int v = 0; v < mesh.vertex_count(); ++v)
      nearest[v] = std::min(nearest[v], (mesh.positions.row(v) - mesh.positions.row(next)).norm());
    next = static_cast<int>(std::max_element(nearest.begin(), nearest.end()) - nearest.begin());
  }
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(34.0 * M_PI / 180, Eigen::Vector3d(0.3, 1, 0.2).normalized())
          .toRotationMatrix();
  const Eigen::RowVector3d centre = mesh.positions.colwise().mean();
  const Eigen::MatrixX3d rotated =
      ((mesh.positions.rowwise() - centre) * rotation.transpose()).rowwise() + centre;
  const double diagonal =
      (mesh.positions.colwise().maxCoeff() - mesh.positions.colwise().minCoeff()).norm();

  const ArapEditor editor(mesh, region);
  const ArapResult result = editor.solve(rows_of(rotated, region.handles), ArapOptions{}, nullptr);
  const double error = max_distance(result.positions, rotated) / diagonal;
  std::printf("rigid rotation: %d iterations, error %.3g of the diagonal, energy %.3g -> %.3g\n",
              result.iterations, error, result.energies.front(), result.energies.back());
  EXPECT_LT(error, 1e-3);
  EXPECT_TRUE(result.converged);
  // Without the acceleration, as many plain local-global steps stay far off.
  ArapOptions plain;
  plain.anderson_history = 0;
  plain.tolerance = 0;
  plain.max_iterations = result.iterations;
  EXPECT_GT(max_distance(editor.solve(rows_of(rotated, region.handles), plain, nullptr).positions,
                         rotated) /
                diagonal,
            10 * error);
}

// Sessions built on the mesh's operators (or ARAP weights) kept by a front end give the answers of
// sessions that build their own, and the floating-part rule holds through them; operators of
// another mesh are refused.
TEST(Editing, SessionsOnSharedOperatorsAnswerAsSessionsThatBuildTheirOwn) {
  const SphereCase c;
  for (const LaplacianKind kind :
       {LaplacianKind::cotan, LaplacianKind::graph, LaplacianKind::robust}) {
    const LaplaceOperators ops =
        laplace_operators(kind, MassKind::voronoi, c.mesh.positions, c.mesh.triangles);
    EXPECT_EQ(LaplacianEditor(c.mesh, ops, kind, c.region).solve(c.targets),
              LaplacianEditor(c.mesh, kind, c.region).solve(c.targets));
  }
  const ArapWeights weights = arap_weights(c.mesh);
  ArapOptions options;
  options.max_iterations = 5;
  EXPECT_EQ(ArapEditor(c.mesh, weights, c.region).solve(c.targets, options, nullptr).positions,
            ArapEditor(c.mesh, c.region).solve(c.targets, options, nullptr).positions);

  const Mesh two = with_shifted_copy(c.mesh);  // the second sphere all ROI, no constraint
  EditRegion floating = c.region;
  floating.roi = all_vertices(two);
  const LaplaceOperators two_ops =
      laplace_operators(LaplacianKind::cotan, MassKind::voronoi, two.positions, two.triangles);
  expect_parameter_error([&] { LaplacianEditor(two, two_ops, LaplacianKind::cotan, floating); },
                         "containing vertex 162 lies entirely in the ROI with no anchor or handle");
  expect_parameter_error([&] { ArapEditor(two, arap_weights(two), floating); },
                         "containing vertex 162 lies entirely in the ROI with no anchor or handle");
  // The first sphere's vertices alone, one anchor on the second: held.
  floating.anchors.push_back(200);
  EXPECT_NO_THROW(ArapEditor(two, arap_weights(two), floating));
  expect_parameter_error(
      [&] {
        LaplacianEditor(two,
                        laplace_operators(LaplacianKind::cotan, MassKind::voronoi, c.mesh.positions,
                                          c.mesh.triangles),
                        LaplacianKind::cotan, c.region);
      },
      "of another mesh");
  expect_parameter_error([&] { ArapEditor(two, weights, c.region); }, "of another mesh");
}

TEST(Arap, BadInputIsAClearParameterError) {
  const SphereCase c;
  EditRegion r = c.region;
  r.anchors.push_back(r.handles[1]);
  expect_parameter_error([&] { ArapEditor(c.mesh, r); }, "is both a handle and an anchor");
  r = c.region;
  r.roi.clear();
  expect_parameter_error([&] { ArapEditor(c.mesh, r); }, "the ROI is empty");
  ArapEditor editor(c.mesh, c.region);
  Eigen::MatrixX3d targets = c.targets;
  targets(0, 0) = std::numeric_limits<double>::infinity();
  expect_parameter_error([&] { editor.solve(targets); },
                         "handle target 0 is not a finite position");
  expect_parameter_error([&] { editor.solve(c.targets, {0, 1e-4}); }, "at least 1 iteration");
  expect_parameter_error([&] { editor.solve(c.targets, {5, std::nan("")}); }, "tolerance");
  ArapOptions negative;
  negative.threads = -1;
  expect_parameter_error([&] { editor.solve(c.targets, negative); }, "thread count");
}

}  // namespace
}  // namespace lapmesh
