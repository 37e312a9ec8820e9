#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <ostream>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Dense>
#include <Eigen/SparseCholesky>

#include "lapmesh/clean.h"
#include "lapmesh/error.h"
#include "lapmesh/primitives.h"
#include "lapmesh/spectrum.h"
#include "support.h"

namespace lapmesh {
namespace {

Mesh load_clean(const std::string& name) {
  return clean_mesh(read_mesh_file(test::test_mesh(name)));
}

SpectrumOptions with(int k, SpectrumMethod method = SpectrumMethod::automatic) {
  SpectrumOptions options;
  options.k = k;
  options.method = method;
  return options;
}

std::vector<double> reference_eigenvalues(const std::string& mesh, const std::string& kind) {
  return test::reference_json()[mesh]["eigenvalues." + kind].get<std::vector<double>>();
}

// Eigenvalues against the independent reference: 1e-6 relative, and zeros to 1e-6 of the
// spectrum's scale (the second reference eigenvalue).
void expect_reference(const Eigenbasis& basis, const std::vector<double>& reference,
                      const std::string& what) {
  ASSERT_LE(static_cast<size_t>(basis.size()), reference.size()) << what;
  for (int i = 0; i < basis.size(); ++i) {
    const double tolerance = 1e-6 * std::max(std::abs(reference[i]), reference[1]);
    EXPECT_NEAR(basis.eigenvalues[i], reference[i], tolerance) << what << " eigenvalue " << i;
  }
}

double orthonormality_defect(const Eigenbasis& basis) {
  const Eigen::MatrixXd gram = basis.vectors.transpose() * basis.mass.asDiagonal() * basis.vectors;
  return (gram - Eigen::MatrixXd::Identity(basis.size(), basis.size())).cwiseAbs().maxCoeff();
}

// max_i ||L phi_i - lambda_i M phi_i||_{M^-1} / max(lambda_i, the first non-zero lambda):
// relative residuals.
double worst_residual(const Eigen::SparseMatrix<double>& L, const Eigenbasis& basis) {
  const Eigen::MatrixXd residual =
      L * basis.vectors - basis.mass.asDiagonal() * basis.vectors * basis.eigenvalues.asDiagonal();
  double worst = 0;
  int first = std::min(1, basis.size() - 1);
  while (first + 1 < basis.size() && basis.eigenvalues[first] == 0) ++first;
  const double floor = basis.eigenvalues[first];
  for (int i = 0; i < basis.size(); ++i) {
    const double norm = std::sqrt(residual.col(i).cwiseAbs2().cwiseQuotient(basis.mass).sum());
    worst = std::max(worst, norm / std::max(std::abs(basis.eigenvalues[i]), floor));
  }
  return worst;
}

// Number of eigenvalues of L phi = lambda M phi below mu (Sylvester's law of inertia on the
// LDL^T factorisation of L - mu M): proves that no eigenvalue was skipped.
int eigenvalues_below(const Eigen::SparseMatrix<double>& L, const Eigen::VectorXd& mass,
                      double mu) {
  Eigen::SparseMatrix<double> shifted = L;
  for (int i = 0; i < L.rows(); ++i) shifted.coeffRef(i, i) -= mu * mass[i];
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(shifted);
  EXPECT_EQ(ldlt.info(), Eigen::Success);
  return static_cast<int>((ldlt.vectorD().array() < 0).count());
}

Mesh two_spheres() {
  const Mesh a = icosphere(3);
  Mesh mesh;
  const int n = a.vertex_count(), m = a.face_count();
  mesh.positions.resize(2 * n, 3);
  mesh.positions << a.positions, (a.positions.rowwise() + Eigen::RowVector3d(3, 0, 0));
  mesh.triangles.resize(2 * m, 3);
  mesh.triangles << a.triangles, (a.triangles.array() + n).matrix();
  return mesh;
}

TEST(Spectrum, UnitSphereHasSphericalHarmonicEigenvalues) {
  const Mesh sphere = icosphere(6);
  ASSERT_GE(sphere.vertex_count(), 40000);
  const Eigenbasis basis =
      compute_eigenbasis(sphere, LaplacianKind::cotan, MassKind::voronoi, with(25));
  ASSERT_EQ(basis.size(), 25);
  // l(l+1) with multiplicity 2l+1, l = 0..4.
  int index = 0;
  for (int l = 0; l <= 4; ++l)
    for (int copy = 0; copy < 2 * l + 1; ++copy, ++index) {
      const double expected = l * (l + 1.0);
      EXPECT_NEAR(basis.eigenvalues[index], expected, l == 0 ? 1e-8 : 0.01 * expected)
          << "index " << index;
    }
  EXPECT_LT(orthonormality_defect(basis), 1e-8);
}

TEST(Spectrum, ClusterCutByKIsReturnedCorrectly) {
  const Mesh sphere = icosphere(5);
  const Eigen::SparseMatrix<double> L = cotan_laplacian(sphere.positions, sphere.triangles);
  for (const SpectrumMethod method : {SpectrumMethod::lanczos, SpectrumMethod::block}) {
    for (const int k : {7, 12}) {
      const Eigenbasis basis =
          compute_eigenbasis(sphere, LaplacianKind::cotan, MassKind::voronoi, with(k, method));
      const std::vector<double> expected = {0, 2, 2, 2, 6, 6, 6, 6, 6, 12, 12, 12};
      for (int i = 0; i < k; ++i)
        EXPECT_NEAR(basis.eigenvalues[i], expected[i], 0.01 * std::max(1.0, expected[i]))
            << "k " << k << " index " << i;
      // Every returned value belongs to the true bottom of the spectrum: exactly i eigenvalues
      // lie below the midpoint between the i-th and (i+1)-th distinct clusters.
      const double mu = k == 7 ? 4.0 : 9.0;
      const auto returned_below = (basis.eigenvalues.array() < mu).count();
      EXPECT_EQ(eigenvalues_below(L, basis.mass, mu), returned_below);
      EXPECT_LT(worst_residual(L, basis), 1e-6);
      EXPECT_LT(orthonormality_defect(basis), 1e-8);
    }
  }
}

// Every mesh of the shared reference in every kind it lists, through the public API.
struct ReferenceMesh {
  const char* file;
  SpectrumMethod method;
};

struct ReferenceKind {
  const char* key;  // reference.json: "eigenvalues.<key>"
  LaplacianKind laplacian;
  MassKind mass;  // unused by the graph Laplacian (M = I)
};

const ReferenceMesh kReferenceMeshes[] = {
    {"hand_lowres.obj", SpectrumMethod::automatic},  // open: Neumann boundary
    {"hand_lowres.obj", SpectrumMethod::block},
    {"spot_low_resolution.obj", SpectrumMethod::automatic},
    {"spot_low_resolution.obj", SpectrumMethod::block},
    {"fandisk.obj", SpectrumMethod::automatic},
    {"spot.obj", SpectrumMethod::automatic},
    // Area 0.057: a fixed tiny shift makes L - sigma M nearly singular here (see spectrum.cpp).
    {"stanford-bunny.obj", SpectrumMethod::automatic},
    // 19 needles (an angle under 1 degree) and 4 caps (over 179 degrees).
    {"nefertiti.obj", SpectrumMethod::automatic},
};

const ReferenceKind kReferenceKinds[] = {
    {"cotan.voronoi", LaplacianKind::cotan, MassKind::voronoi},
    {"cotan.barycentric", LaplacianKind::cotan, MassKind::barycentric},
    {"graph.identity", LaplacianKind::graph, MassKind::voronoi},
};

void PrintTo(const ReferenceMesh& mesh, std::ostream* out) {
  *out << mesh.file << (mesh.method == SpectrumMethod::block ? " block" : "");
}
void PrintTo(const ReferenceKind& kind, std::ostream* out) { *out << kind.key; }

class SpectrumReference : public testing::TestWithParam<std::tuple<ReferenceMesh, ReferenceKind>> {
};

TEST_P(SpectrumReference, EigenvaluesMatch) {
  const auto& [reference_mesh, kind] = GetParam();
  const std::string what = std::string(reference_mesh.file) + " " + kind.key;
  const Mesh mesh = load_clean(reference_mesh.file);
  ASSERT_EQ(mesh.vertex_count(),
            test::reference_json()[reference_mesh.file]["vertices_after_cleaning"].get<int>());
  const std::vector<double> reference = reference_eigenvalues(reference_mesh.file, kind.key);
  const int k = static_cast<int>(reference.size());
  const Eigenbasis basis =
      compute_eigenbasis(mesh, kind.laplacian, kind.mass, with(k, reference_mesh.method));
  ASSERT_EQ(basis.size(), k) << what;
  expect_reference(basis, reference, what);
  EXPECT_LT(worst_residual(laplacian(kind.laplacian, mesh.positions, mesh.triangles), basis), 1e-6)
      << what;
}

std::string reference_case_name(const testing::TestParamInfo<SpectrumReference::ParamType>& info) {
  const auto& [reference_mesh, kind] = info.param;
  std::string name = std::filesystem::path(reference_mesh.file).stem().string() + "_" + kind.key;
  if (reference_mesh.method == SpectrumMethod::block) name += "_block";
  std::replace_if(
      name.begin(), name.end(), [](char c) { return !std::isalnum(static_cast<unsigned char>(c)); },
      '_');
  return name;
}

INSTANTIATE_TEST_SUITE_P(SharedMeshes, SpectrumReference,
                         testing::Combine(testing::ValuesIn(kReferenceMeshes),
                                          testing::ValuesIn(kReferenceKinds)),
                         reference_case_name);

TEST(Spectrum, EigenvectorsSpanTheDenseSolutionsEigenspaces) {
  const Mesh mesh = load_clean("spot_low_resolution.obj");
  const Eigenbasis dense = compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi,
                                              with(40, SpectrumMethod::dense));
  for (const SpectrumMethod method : {SpectrumMethod::lanczos, SpectrumMethod::block}) {
    const Eigenbasis sparse =
        compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi, with(40, method));
    // Compare projectors on each group of (nearly) equal eigenvalues: C = Phi_s^T M Phi_d
    // restricted to the group must be orthogonal, whatever the signs or rotations.
    int start = 0;
    while (start < 39) {  // the last group may continue past k; leave it out
      int end = start + 1;
      while (end < 40 && dense.eigenvalues[end] - dense.eigenvalues[end - 1] <
                             1e-4 * std::max(1.0, dense.eigenvalues[end]))
        ++end;
      if (end == 40) break;
      const int size = end - start;
      const Eigen::MatrixXd overlap = sparse.vectors.middleCols(start, size).transpose() *
                                      dense.mass.asDiagonal() *
                                      dense.vectors.middleCols(start, size);
      EXPECT_LT((overlap.transpose() * overlap - Eigen::MatrixXd::Identity(size, size))
                    .cwiseAbs()
                    .maxCoeff(),
                1e-8)
          << "eigenspace " << start << ".." << end - 1;
      start = end;
    }
  }
}

TEST(Spectrum, BasisIsMassOrthonormalWithSmallResiduals) {
  const Mesh mesh = load_clean("spot.obj");
  const Eigen::SparseMatrix<double> L = cotan_laplacian(mesh.positions, mesh.triangles);
  for (const SpectrumMethod method : {SpectrumMethod::lanczos, SpectrumMethod::block}) {
    const Eigenbasis basis =
        compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi, with(60, method));
    EXPECT_LT(orthonormality_defect(basis), 1e-8);
    EXPECT_LT(worst_residual(L, basis), 1e-6);
    EXPECT_TRUE(std::is_sorted(basis.eigenvalues.data(), basis.eigenvalues.data() + basis.size()));
  }
}

// k a large fraction of n: the Krylov blocks are orthogonalised against hundreds of locked pairs
// over many cycles. The basis' rounding-sized components along the locked pairs used to be copied
// into each new block after the locked pass and grew block by block (fastest when k is a large
// fraction of n): on hand_lowres at k = 300 the pairs lost orthogonality (7e-9) and the check
// failed; spot.obj failed the same way at k = 400..1000. Against SciPy's dense eigh.
TEST(Spectrum, BlockMethodStaysOrthonormalWhenKIsALargeFractionOfN) {
  const Mesh mesh = load_clean("hand_lowres.obj");
  const nlohmann::json reference = nlohmann::json::parse(
      read_file_bytes(test::reference_file("hand_lowres.cotan.voronoi.eigenvalues.json")));
  const std::vector<double> values = reference["eigenvalues"].get<std::vector<double>>();
  const Eigenbasis basis = compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi,
                                              with(300, SpectrumMethod::block));
  ASSERT_GE(basis.size(), 300);
  ASSERT_LE(static_cast<size_t>(basis.size()), values.size());
  for (int i = 0; i < basis.size(); ++i)
    EXPECT_NEAR(basis.eigenvalues[i], values[i], 1e-10 * std::max(std::abs(values[i]), values[1]))
        << i;
  EXPECT_LT(orthonormality_defect(basis), 1e-10);
  EXPECT_LT(worst_residual(cotan_laplacian(mesh.positions, mesh.triangles), basis), 1e-6);
}

TEST(Spectrum, BlockKrylovWithManyRestartsEqualsOneLanczosRun) {
  const Mesh mesh = load_clean("fandisk.obj");
  const Eigen::SparseMatrix<double> L = cotan_laplacian(mesh.positions, mesh.triangles);
  const Eigen::VectorXd mass = vertex_areas(MassKind::voronoi, mesh.positions, mesh.triangles);
  const Eigenbasis single = compute_eigenbasis(L, mass, with(80, SpectrumMethod::lanczos));
  SpectrumOptions narrow = with(80, SpectrumMethod::block);
  narrow.basis_size = 48;  // many restarts and locked groups
  const Eigenbasis blocked = compute_eigenbasis(L, mass, narrow);
  for (int i = 0; i < 80; ++i)
    EXPECT_NEAR(blocked.eigenvalues[i], single.eigenvalues[i],
                1e-9 * std::max(1.0, single.eigenvalues[i]))
        << i;
  // And no eigenvalue was skipped: the inertia below the widest late gap matches.
  int gap = 70;
  for (int i = 70; i < 79; ++i)
    if (single.eigenvalues[i + 1] - single.eigenvalues[i] >
        single.eigenvalues[gap + 1] - single.eigenvalues[gap])
      gap = i;
  EXPECT_EQ(
      eigenvalues_below(L, mass, 0.5 * (single.eigenvalues[gap] + single.eigenvalues[gap + 1])),
      gap + 1);
}

TEST(Spectrum, TwoComponentsHaveTwoZeroEigenvalues) {
  const Mesh mesh = two_spheres();
  for (const SpectrumMethod method :
       {SpectrumMethod::automatic, SpectrumMethod::lanczos, SpectrumMethod::block}) {
    const Eigenbasis basis =
        compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi, with(8, method));
    EXPECT_NEAR(basis.eigenvalues[0], 0.0, 1e-9);
    EXPECT_NEAR(basis.eigenvalues[1], 0.0, 1e-9);
    EXPECT_NEAR(basis.eigenvalues[2], 2.0, 0.05);  // the l = 1 harmonics of both spheres
    EXPECT_NEAR(basis.eigenvalues[7], 2.0, 0.05);
  }
}

// `copies` icospheres(1) of radius 1 + 0.1 i placed apart: as many components, each with its
// own spectrum (the unit one's divided by the radius squared), l = 1 a triple in each.
Mesh scattered_spheres(int copies) {
  const Mesh a = icosphere(1);
  const int n = a.vertex_count(), m = a.face_count();
  Mesh mesh;
  mesh.positions.resize(copies * n, 3);
  mesh.triangles.resize(copies * m, 3);
  for (int i = 0; i < copies; ++i) {
    mesh.positions.middleRows(i * n, n) =
        (a.positions * (1 + 0.1 * i)).rowwise() + Eigen::RowVector3d(10.0 * i, 0, 0);
    mesh.triangles.middleRows(i * m, m) = (a.triangles.array() + i * n).matrix();
  }
  return mesh;
}

TEST(Spectrum, ManyComponentsGiveTheirIndicatorsAsZeroPairs) {
  const Mesh mesh = scattered_spheres(44);  // 1,848 vertices: the block method
  const Eigen::SparseMatrix<double> L = cotan_laplacian(mesh.positions, mesh.triangles);
  const int n = mesh.vertex_count(), per = icosphere(1).vertex_count();
  // k = 20 < 44 zero eigenvalues: refused before ("a cluster of equal eigenvalues extends more
  // than 8 past k"), now the first 20 indicators, no solve.
  const Eigenbasis zeros =
      compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi, with(20));
  ASSERT_EQ(zeros.size(), 20);
  EXPECT_EQ(zeros.eigenvalues, Eigen::VectorXd::Zero(20));
  EXPECT_LT(orthonormality_defect(zeros), 1e-12);
  for (int c = 0; c < 20; ++c) {
    const double area = zeros.mass.segment(c * per, per).sum();
    for (int v = 0; v < n; ++v)
      ASSERT_NEAR(zeros.vectors(v, c), v / per == c ? 1 / std::sqrt(area) : 0.0, 1e-12);
  }
  // k = 48: the 44 zeros, then 4 of the two largest spheres' l = 1 triples: the second triple is
  // cut, so it is returned whole (50 pairs). (The dense solve's extension: the next test.)
  for (const SpectrumMethod method : {SpectrumMethod::block, SpectrumMethod::lanczos}) {
    const Eigenbasis basis =
        compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi, with(48, method));
    ASSERT_EQ(basis.size(), 50);
    EXPECT_EQ(basis.eigenvalues.head(44), Eigen::VectorXd::Zero(44));
    // Independently: each component alone by a dense generalised solve, all values merged.
    std::vector<double> expected;
    const Mesh one = icosphere(1);
    for (int i = 0; i < 44; ++i) {
      Mesh scaled = one;
      scaled.positions *= 1 + 0.1 * i;
      const Eigenbasis alone = test::dense_eigenbasis(scaled, LaplacianKind::cotan, 4);
      for (int j = 0; j < 4; ++j) expected.push_back(j == 0 ? 0.0 : alone.eigenvalues[j]);
    }
    std::sort(expected.begin(), expected.end());
    for (int i = 44; i < 50; ++i)
      EXPECT_NEAR(basis.eigenvalues[i], expected[i], 1e-9 * expected[i]) << i;
    EXPECT_LT(orthonormality_defect(basis), 1e-10);
    EXPECT_LT(worst_residual(L, basis), 1e-6);
    EXPECT_EQ(eigenvalues_below(L, basis.mass, 0.5 * (expected[49] + expected[50])), 50);
  }
  // The same request gives the same bytes.
  const Eigenbasis first = compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi,
                                              with(48, SpectrumMethod::block));
  const Eigenbasis again = compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi,
                                              with(48, SpectrumMethod::block));
  EXPECT_EQ(first.eigenvalues, again.eigenvalues);
  EXPECT_EQ(first.vectors, again.vectors);
}

TEST(Spectrum, SphereClustersCutByKAreExtended) {
  // l(l+1) has multiplicity 2l+1 on the sphere; the icosahedral symmetry keeps l = 1 (3) and
  // l = 2 (5) exact clusters on an icosphere.
  const Mesh small = icosphere(2), large = icosphere(4);  // 162 (dense), 2,562 vertices
  for (const auto& [mesh, method] :
       {std::pair{&small, SpectrumMethod::automatic}, std::pair{&large, SpectrumMethod::block},
        std::pair{&large, SpectrumMethod::lanczos}}) {
    for (const auto& [k, returned] : {std::pair{2, 4}, std::pair{4, 4}, std::pair{6, 9}}) {
      const Eigenbasis basis =
          compute_eigenbasis(*mesh, LaplacianKind::cotan, MassKind::voronoi, with(k, method));
      EXPECT_EQ(basis.size(), returned) << "k " << k << ", " << mesh->vertex_count();
      EXPECT_EQ(basis.eigenvalues[0], 0.0);
      EXPECT_NEAR(basis.eigenvalues[returned - 1], returned == 4 ? 2.0 : 6.0, 0.2);
      EXPECT_LT(orthonormality_defect(basis), 1e-10);
    }
  }
}

TEST(Spectrum, OpenMeshGetsNeumannSpectrum) {
  // hand_lowres has a boundary loop: the natural boundary condition keeps a constant
  // eigenvector with eigenvalue 0 (Dirichlet would not).
  const Mesh mesh = load_clean("hand_lowres.obj");
  const Eigenbasis basis = compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi,
                                              with(10, SpectrumMethod::block));
  EXPECT_NEAR(basis.eigenvalues[0], 0.0, 1e-9);
  const Eigen::VectorXd first = basis.vectors.col(0);
  EXPECT_LT((first.array() - first.mean()).abs().maxCoeff(), 1e-8 * first.cwiseAbs().maxCoeff());
  expect_reference(basis, reference_eigenvalues("hand_lowres.obj", "cotan.voronoi"), "hand block");
}

TEST(Spectrum, TooLargeKIsAClearError) {
  const Mesh hand = load_clean("hand_lowres.obj");
  EXPECT_THROW(compute_eigenbasis(hand, LaplacianKind::cotan, MassKind::voronoi, with(811)),
               ParameterError);
  EXPECT_THROW(compute_eigenbasis(hand, LaplacianKind::cotan, MassKind::voronoi, with(0)),
               ParameterError);
  // k = n on a tiny mesh is the full dense solve.
  const Eigenbasis all =
      compute_eigenbasis(hand, LaplacianKind::graph, MassKind::voronoi, with(810));
  EXPECT_EQ(all.size(), 810);
  const Mesh fandisk = load_clean("fandisk.obj");
  try {
    compute_eigenbasis(fandisk, LaplacianKind::cotan, MassKind::voronoi,
                       with(fandisk.vertex_count() - 1));
    FAIL() << "no error for k = n - 1";
  } catch (const ParameterError& e) {
    EXPECT_NE(std::string(e.what()).find("too large"), std::string::npos) << e.what();
  }
}

TEST(Spectrum, CancellationStopsTheComputation) {
  const Mesh mesh = load_clean("spot.obj");
  for (const SpectrumMethod method : {SpectrumMethod::lanczos, SpectrumMethod::block}) {
    std::atomic<bool> cancel{false};
    SpectrumOptions options = with(60, method);
    double last = 0;
    options.cancel = &cancel;
    options.progress = [&](double fraction) {
      last = fraction;
      if (fraction > 0) cancel = true;
    };
    EXPECT_THROW(compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi, options),
                 Cancelled);
    EXPECT_LT(last, 1.0);
  }
}

TEST(Spectrum, ProgressRisesToOne) {
  const Mesh mesh = load_clean("fandisk.obj");
  std::vector<double> seen;
  SpectrumOptions options = with(30, SpectrumMethod::block);
  options.progress = [&](double fraction) { seen.push_back(fraction); };
  compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi, options);
  ASSERT_GE(seen.size(), 3u);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_EQ(seen.front(), 0.0);
  EXPECT_EQ(seen.back(), 1.0);
}

// The block method hands out the pairs it has locked while it runs: each time more of them, each
// set the first pairs of the final answer (same eigenvalues, same vectors up to sign) and
// M-orthonormal. The other methods have nothing final before the end and never call.
TEST(Spectrum, BlockMethodPublishesTheFirstPairsWhileItRuns) {
  const Mesh mesh = load_clean("spot.obj");
  struct Partial {
    Eigen::VectorXd values;
    Eigen::MatrixXd vectors;
  };
  std::vector<Partial> seen;
  SpectrumOptions options = with(120, SpectrumMethod::block);
  options.locked_pairs_interval = 0;  // every new group, so this small mesh gives several
  options.locked_pairs = [&](Eigen::VectorXd values, Eigen::MatrixXd vectors) {
    seen.push_back({std::move(values), std::move(vectors)});
  };
  const Eigenbasis basis =
      compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi, options);
  ASSERT_GE(seen.size(), 2u);
  for (size_t s = 0; s < seen.size(); ++s) {
    const Partial& partial = seen[s];
    const Eigen::Index count = partial.values.size();
    ASSERT_GT(count, 0);
    ASSERT_LT(count, basis.size());
    ASSERT_EQ(partial.vectors.rows(), mesh.vertex_count());
    ASSERT_EQ(partial.vectors.cols(), count);
    if (s > 0) {
      EXPECT_GT(count, seen[s - 1].values.size());
    }
    EXPECT_TRUE(std::is_sorted(partial.values.data(), partial.values.data() + count));
    const Eigen::MatrixXd gram =
        partial.vectors.transpose() * basis.mass.asDiagonal() * partial.vectors;
    EXPECT_LT((gram - Eigen::MatrixXd::Identity(count, count)).cwiseAbs().maxCoeff(), 1e-10);
    for (Eigen::Index i = 0; i < count; ++i) {
      EXPECT_NEAR(partial.values[i], basis.eigenvalues[i],
                  1e-10 * std::max(1.0, basis.eigenvalues[i]))
          << i;
      // Same vector up to sign, unless lambda_i is one of a close pair (then only the span is
      // fixed).
      const double overlap =
          std::abs(partial.vectors.col(i).dot(basis.mass.asDiagonal() * basis.vectors.col(i)));
      const bool close =
          (i > 0 &&
           basis.eigenvalues[i] - basis.eigenvalues[i - 1] < 1e-6 * basis.eigenvalues[i]) ||
          basis.eigenvalues[i + 1] - basis.eigenvalues[i] < 1e-6 * basis.eigenvalues[i];
      if (!close) {
        EXPECT_NEAR(overlap, 1.0, 1e-9) << i;
      }
    }
  }
  for (const SpectrumMethod method : {SpectrumMethod::lanczos, SpectrumMethod::dense}) {
    const Mesh small = load_clean("spot_low_resolution.obj");
    int calls = 0;
    SpectrumOptions other = with(30, method);
    other.locked_pairs_interval = 0;
    other.locked_pairs = [&](Eigen::VectorXd, Eigen::MatrixXd) { ++calls; };
    compute_eigenbasis(small, LaplacianKind::cotan, MassKind::voronoi, other);
    EXPECT_EQ(calls, 0);
  }
}

// The callback is throttled: with an interval longer than the run it is never called.
TEST(Spectrum, PublishingLockedPairsIsThrottled) {
  const Mesh mesh = load_clean("fandisk.obj");
  int calls = 0;
  SpectrumOptions options = with(60, SpectrumMethod::block);
  options.locked_pairs_interval = 3600;
  options.locked_pairs = [&](Eigen::VectorXd, Eigen::MatrixXd) { ++calls; };
  compute_eigenbasis(mesh, LaplacianKind::cotan, MassKind::voronoi, options);
  EXPECT_EQ(calls, 0);
}

}  // namespace
}  // namespace lapmesh
