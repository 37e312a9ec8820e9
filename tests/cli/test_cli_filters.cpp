// The filters tests that run the lapmesh binary.
#include <gtest/gtest.h>
#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>
#include "cli_support.h"
#include "lapmesh/clean.h"
#include "lapmesh/colormap.h"
#include "lapmesh/error.h"
#include "lapmesh/filters.h"
#include "lapmesh/io/basis_file.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/mesh_hash.h"
#include "lapmesh/primitives.h"

namespace lapmesh {
namespace {

using test::dense_eigenbasis;
using test::max_abs;

// Against the dense basis: the CLI computes its own with the sparse eigensolver.
TEST(FilterCli, LowpassMatchesADenseBasis) {
  test::TempDir dir;
  const std::string input = test::test_mesh("spot_low_resolution.obj");
  const Mesh mesh = clean_mesh(read_mesh_file(input));
  const auto result =
      test::run_lapmesh("filter " + input + " --laplacian cotan --type lowpass --k 30 --out " +
                        (dir / "lowpass.obj"));
  ASSERT_EQ(result.status, 0) << result.output;
  const Mesh written = read_mesh_file(dir / "lowpass.obj");
  EXPECT_EQ(written.triangles, mesh.triangles);
  const Eigenbasis basis = dense_eigenbasis(mesh, LaplacianKind::cotan, 30);
  const Eigen::MatrixX3d expected =
      lowpass_filter(basis, spectral_coefficients(basis, mesh.positions), 30);
  EXPECT_LT(max_abs(written.positions - expected), 1e-7);
  EXPECT_GT(max_abs(written.positions - mesh.positions), 1e-3);
}

TEST(FilterCli, BasisFileIsUsedAndChecked) {
  test::TempDir dir;
  const std::string input = test::test_mesh("hand_lowres.obj");
  const Mesh mesh = clean_mesh(read_mesh_file(input));
  const Eigenbasis basis = dense_eigenbasis(mesh, LaplacianKind::graph, 40);
  {
    std::ofstream(dir / "basis.bin", std::ios::binary)
        << write_basis_file(basis, mesh_content_hash(mesh));
  }
  const std::string with_basis = " --basis " + (dir / "basis.bin") + " --out " + (dir / "out.obj");
  const Eigen::MatrixX3d c = spectral_coefficients(basis, mesh.positions);

  auto result =
      test::run_lapmesh("filter " + input + " --type bandreject --frequencies 2,5" + with_basis);
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_LT(max_abs(read_mesh_file(dir / "out.obj").positions -
                    transfer_filter(basis, mesh.positions, c, bandreject_gains(40, {2, 5}))),
            1e-12);

  result = test::run_lapmesh("filter " + input + " --type heat --t 0.5 --basis-k 20" + with_basis);
  ASSERT_EQ(result.status, 0) << result.output;
  Eigenbasis first20 = basis;
  first20.eigenvalues.conservativeResize(20);
  first20.vectors.conservativeResize(Eigen::NoChange, 20);
  EXPECT_LT(max_abs(read_mesh_file(dir / "out.obj").positions -
                    transfer_filter(first20, mesh.positions, c.topRows(20),
                                    heat_gains(first20.eigenvalues, 0.5))),
            1e-12);

  // A list option from @FILE: the gains, whitespace-separated.
  { std::ofstream(dir / "gains.txt") << "1 0.5\n0 2\n"; }
  result = test::run_lapmesh("filter " + input + " --type transfer --gains @" +
                             (dir / "gains.txt") + with_basis);
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_LT(max_abs(read_mesh_file(dir / "out.obj").positions -
                    transfer_filter(basis, mesh.positions, c, Eigen::Vector4d(1, 0.5, 0, 2))),
            1e-12);

  const std::pair<std::string, std::string> failures[] = {
      {input + " --type lowpass --k 41",
       "the basis has 40 eigenpairs but a lowpass filter needs 41"},
      {input + " --type lowpass --k 4 --laplacian cotan", "--laplacian cotan but the basis in"},
      {test::test_mesh("spot_low_resolution.obj") + " --type lowpass --k 4",
       "was computed for another mesh"},
  };
  for (const auto& [arguments, message] : failures) {
    result = test::run_lapmesh("filter " + arguments + with_basis);
    EXPECT_EQ(result.status, 2) << arguments;
    EXPECT_NE(result.output.find(message), std::string::npos) << arguments << ": " << result.output;
  }
  std::ofstream(dir / "basis.bin", std::ios::binary | std::ios::app) << "x";
  result = test::run_lapmesh("filter " + input + " --type lowpass --k 4" + with_basis);
  EXPECT_EQ(result.status, 2) << result.output;
}

TEST(FilterCli, BadSpectralOptionsExitWithStatus2AndAMessage) {
  test::TempDir dir;
  const std::string mesh = test::test_mesh("hand_lowres.obj") + " --out " + (dir / "out.obj");
  test::expect_cli_errors(
      "filter " + mesh,
      {
          {"--type lowpass --k 0", "--k (the frequencies kept) must be at least 1, got 0"},
          {"--type lowpass --k many", "--k: expected an integer, got 'many'"},
          {"--type lowpass", "a lowpass filter needs --k"},
          {"--type bandreject --frequencies 3,,4",
           "--frequencies: expected a comma-separated list or @FILE, got '3,,4'"},
          {"--type bandreject --frequencies 3,-1", "--frequencies: frequency -1 is negative"},
          {"--type heat --t -1", "--t must be a finite number >= 0, got -1"},
          {"--type transfer --gains 1,nan", "--gains: expected a finite number, got 'nan'"},
          {"--type transfer --gains @" + (dir / "missing.txt"), "cannot open"},
          {"--type lowpass --k 5 --t 1", "unknown option --t"},
          {"--type lowpass --k 5 --basis-k 3",
           "--basis-k 3 is smaller than the 5 eigenpairs a lowpass filter needs"},
          {"--laplacian cotan",
           "a filter needs --type: one of lowpass, bandreject, transfer, heat,"},
          {"--type sharpen", "--type must be one of lowpass, bandreject"},
          {"--type lowpass --k 5 --laplacian fancy", "--laplacian: unknown Laplacian 'fancy'"},
          // The old spellings are unknown options, never silently something else.
          {"--type lowpass --k 5 --lowpass 5", "unknown option --lowpass"},
          {"--type taubin --smooth taubin", "unknown option --smooth"},
      });
  EXPECT_FALSE(std::filesystem::exists(dir / "out.obj"));
}

}  // namespace
}  // namespace lapmesh
