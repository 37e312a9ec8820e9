// The spectrum_io tests that run the lapmesh binary.
#include <cstring>
#include <fstream>
#include <string>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include "lapmesh/clean.h"
#include "lapmesh/error.h"
#include "lapmesh/io/basis_file.h"
#include "lapmesh/mesh_hash.h"
#include "lapmesh/primitives.h"
#include "lapmesh/spectrum.h"
#include "cli_support.h"

namespace lapmesh {
namespace {

TEST(SpectrumCli, PrintsEigenvaluesAndWritesABasis) {
  test::TempDir dir;
  const std::string mesh = test::test_mesh("spot_low_resolution.obj");
  const auto result = test::run_lapmesh("spectrum " + mesh + " --laplacian cotan --k 10 --json " +
                                        dir / "out.json" + " --basis " + dir / "basis.bin");
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("spectrum: 100%"), std::string::npos) << result.output;
  const nlohmann::json json = nlohmann::json::parse(read_file_bytes(dir / "out.json"));
  ASSERT_EQ(json["eigenvalues"].size(), 10u);
  const auto reference =
      test::reference_json()["spot_low_resolution.obj"]["eigenvalues.cotan.voronoi"].get<std::vector<double>>();
  EXPECT_NEAR(json["eigenvalues"][5].get<double>(), reference[5], 1e-6 * reference[5]);
  for (const char* phase : {"assembly", "factorization", "iterations"})
    EXPECT_GE(json["seconds"][phase].get<double>(), 0.0) << phase;
  std::uint64_t hash = 0;
  const Eigenbasis basis = read_basis_file(read_file_bytes(dir / "basis.bin"), &hash);
  EXPECT_EQ(hash, mesh_content_hash(clean_mesh(read_mesh_file(mesh))));
  EXPECT_EQ(basis.size(), 10);
  EXPECT_EQ(basis.eigenvalues[5], json["eigenvalues"][5].get<double>());
}

TEST(SpectrumCli, BadKIsExitStatusTwoWithAMessage) {
  const std::string mesh = test::test_mesh("spot_low_resolution.obj");
  const auto too_large = test::run_lapmesh("spectrum " + mesh + " --laplacian graph --k 5000");
  EXPECT_EQ(too_large.status, 2);
  EXPECT_NE(too_large.output.find("exceeds"), std::string::npos) << too_large.output;
  const auto missing = test::run_lapmesh("spectrum " + mesh + " --laplacian graph");
  EXPECT_EQ(missing.status, 2);
  EXPECT_NE(missing.output.find("--k"), std::string::npos) << missing.output;
}

}  // namespace
}  // namespace lapmesh
