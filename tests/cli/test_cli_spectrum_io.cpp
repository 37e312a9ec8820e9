// The spectrum_io tests that run the lapmesh binary.
#include <gtest/gtest.h>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include "cli_support.h"
#include "lapmesh/clean.h"
#include "lapmesh/error.h"
#include "lapmesh/io/basis_file.h"
#include "lapmesh/io/write_mesh.h"
#include "lapmesh/mesh_hash.h"
#include "lapmesh/primitives.h"
#include "lapmesh/spectrum.h"

namespace lapmesh {
namespace {

// k = 2 cuts the icosphere's l = 1 triple: the answer is the whole cluster, and says so.
TEST(SpectrumCli, ClusterCutByKIsReturnedWholeAndSaidSo) {
  test::TempDir dir;
  write_mesh_file(icosphere(2), dir / "sphere.obj");
  const auto result =
      test::run_lapmesh("spectrum " + (dir / "sphere.obj") + " --k 2 --json " + (dir / "out.json"));
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("k = 2 cut a cluster of equal eigenvalues: 4 pairs returned"),
            std::string::npos)
      << result.output;
  const nlohmann::json json = nlohmann::json::parse(read_file_bytes(dir / "out.json"));
  EXPECT_EQ(json["k"], 4);
  EXPECT_EQ(json["requested_k"], 2);
  EXPECT_EQ(json["eigenvalues"].size(), 4u);
}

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
      test::reference_json()["spot_low_resolution.obj"]["eigenvalues.cotan.voronoi"]
          .get<std::vector<double>>();
  EXPECT_NEAR(json["eigenvalues"][5].get<double>(), reference[5], 1e-6 * reference[5]);
  for (const char* phase : {"assembly", "factorization", "iterations"})
    EXPECT_GE(json["seconds"][phase].get<double>(), 0.0) << phase;
  std::uint64_t hash = 0;
  const Eigenbasis basis = read_basis_file(read_file_bytes(dir / "basis.bin"), &hash);
  EXPECT_EQ(hash, mesh_content_hash(clean_mesh(read_mesh_file(mesh))));
  EXPECT_EQ(basis.size(), 10);
  EXPECT_EQ(basis.eigenvalues[5], json["eigenvalues"][5].get<double>());
}

TEST(SpectrumCli, BasisPrecisionFloat32WritesHalfTheBytesThatFilterReads) {
  test::TempDir dir;
  const std::string mesh = test::test_mesh("spot_low_resolution.obj");
  for (const char* precision : {"float64", "float32"}) {
    const auto result = test::run_lapmesh(
        "spectrum " + mesh + " --k 10 --json " + dir / "out.json" + " --basis " +
        dir / (std::string(precision) + ".bin") + " --basis-precision " + precision);
    ASSERT_EQ(result.status, 0) << result.output;
  }
  const std::string wide = read_file_bytes(dir / "float64.bin"),
                    narrow = read_file_bytes(dir / "float32.bin");
  EXPECT_EQ(wide.size() - narrow.size(), 829u * 10 * 4);
  BasisPrecision precision = BasisPrecision::float64;
  read_basis_file(narrow, nullptr, &precision);
  EXPECT_EQ(precision, BasisPrecision::float32);
  const auto filtered = test::run_lapmesh("filter " + mesh + " --type lowpass --k 5 --basis " +
                                          dir / "float32.bin" + " --out " + dir / "smooth.obj");
  EXPECT_EQ(filtered.status, 0) << filtered.output;
  // --basis-precision float32 on a filter rounds the float64 basis to what the float32 file holds.
  const auto rounded =
      test::run_lapmesh("filter " + mesh + " --type lowpass --k 5 --basis " + dir / "float64.bin" +
                        " --basis-precision float32" + " --out " + dir / "rounded.obj");
  EXPECT_EQ(rounded.status, 0) << rounded.output;
  const auto exact = test::run_lapmesh("filter " + mesh + " --type lowpass --k 5 --basis " +
                                       dir / "float64.bin" + " --out " + dir / "exact.obj");
  EXPECT_EQ(exact.status, 0) << exact.output;
  EXPECT_EQ(read_file_bytes(dir / "rounded.obj"), read_file_bytes(dir / "smooth.obj"));
  EXPECT_NE(read_file_bytes(dir / "exact.obj"), read_file_bytes(dir / "smooth.obj"));
  test::expect_cli_errors(
      "spectrum " + mesh + " --k 10",
      {
          {"--basis " + dir / "b.bin" + " --basis-precision float16",
           "--basis-precision must be \"float64\" or \"float32\", got "
           "'float16'"},
          {"--basis-precision float32",
           "--basis-precision applies to the file --basis writes; give --basis"},
      });
}

TEST(SpectrumCli, KDefaultsTo100AndItsRangeIsNamed) {
  test::TempDir dir;
  const std::string mesh = test::test_mesh("spot_low_resolution.obj");
  // The default is the HTTP API's (POST .../spectra without "k").
  const auto plain =
      test::run_lapmesh("spectrum " + mesh + " --laplacian graph --json " + dir / "out.json");
  ASSERT_EQ(plain.status, 0) << plain.output;
  EXPECT_EQ(nlohmann::json::parse(read_file_bytes(dir / "out.json"))["eigenvalues"].size(), 100u);
  test::expect_cli_errors("spectrum " + mesh,
                          {
                              {"--k 5000",
                               "--k must be between 1 and 828 (this mesh's 829 vertices allow at "
                               "most 828 eigenpairs), got 5000"},
                              {"--k 0", "--k must be at least 1, got 0"},
                              {"--k ten", "--k: expected an integer, got 'ten'"},
                              {"--mass lumpy", "--mass: unknown mass 'lumpy'"},
                          });
}

}  // namespace
}  // namespace lapmesh
