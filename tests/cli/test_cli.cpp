#include <gtest/gtest.h>

#include "cli_support.h"
#include "lapmesh/io/matrix_market.h"
#include "requests/json_encode.h"
#include "requests/version.h"

namespace lapmesh {
namespace {

TEST(Cli, InfoJsonHasTheDocumentedKeys) {
  const auto result =
      test::run_lapmesh("info --json " + test::test_mesh("stanford-bunny.obj") + " 2>/dev/null");
  ASSERT_EQ(result.status, 0) << result.output;
  const auto json = nlohmann::json::parse(result.output);
  for (const char* key : {"vertices", "faces", "components", "boundary_loops", "non_manifold_edges",
                          "non_manifold_vertices", "degenerate_faces", "negative_cotan_weights",
                          "removed_unreferenced_vertices", "bbox", "area", "warnings"})
    EXPECT_TRUE(json.contains(key)) << key;
  EXPECT_EQ(json["vertices"], 34834);
  EXPECT_EQ(json["removed_unreferenced_vertices"], 1113);
  EXPECT_EQ(json["boundary_loops"], 5);
}

TEST(Cli, OperatorsWritesTheReferenceMatrices) {
  test::TempDir dir;
  const auto result =
      test::run_lapmesh("operators " + test::test_mesh("hand_lowres.obj") +
                        " --laplacian cotan --mass barycentric --out " + dir.path().string());
  ASSERT_EQ(result.status, 0) << result.output;
  const auto L = read_matrix_market(read_file_bytes(dir / "laplacian.mtx"));
  const auto M = read_matrix_market(read_file_bytes(dir / "mass.mtx"));
  const auto L_ref =
      read_matrix_market(read_file_bytes(test::reference_file("hand_lowres.cotan.laplacian.mtx")));
  const auto M_ref =
      read_matrix_market(read_file_bytes(test::reference_file("hand_lowres.barycentric.mass.mtx")));
  EXPECT_LT(Eigen::MatrixXd(L - L_ref).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT(Eigen::MatrixXd(M - M_ref).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_NE(read_file_bytes(dir / "laplacian.mtx").find("general"), std::string::npos);
}

TEST(Cli, OperatorsRobustWritesGeometryCentralsMatrices) {
  test::TempDir dir;
  const auto result = test::run_lapmesh("operators " + test::test_mesh("spot_low_resolution.obj") +
                                        " --laplacian robust --out " + dir.path().string());
  ASSERT_EQ(result.status, 0) << result.output;
  EXPECT_NE(result.output.find("(robust)"), std::string::npos) << result.output;
  EXPECT_NE(result.output.find("(barycentric)"), std::string::npos) << result.output;
  const auto L = read_matrix_market(read_file_bytes(dir / "laplacian.mtx"));
  const auto M = read_matrix_market(read_file_bytes(dir / "mass.mtx"));
  const auto L_ref = read_matrix_market(
      read_file_bytes(test::reference_file("robust/spot_low_resolution.robust.laplacian.mtx")));
  const auto M_ref = read_matrix_market(
      read_file_bytes(test::reference_file("robust/spot_low_resolution.robust.mass.mtx")));
  // Cotangent weights are dimensionless: 1e-6 of max(1, |entry|) (test_robust_laplacian.cpp).
  EXPECT_LT(Eigen::MatrixXd(L - L_ref).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(Eigen::MatrixXd(M - M_ref).cwiseAbs().maxCoeff(), 1e-12 * M_ref.coeffs().maxCoeff());
}

TEST(Cli, BadInputExitsWithStatus2AndAMessage) {
  test::TempDir dir;
  { std::ofstream(dir / "bad.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n"; }
  auto result = test::run_lapmesh("info " + (dir / "bad.obj"));
  EXPECT_EQ(result.status, 2);
  EXPECT_NE(result.output.find("OBJ line 4: face index 7 out of range (3 vertices)"),
            std::string::npos)
      << result.output;
  result = test::run_lapmesh("info " + (dir / "missing.obj"));
  EXPECT_EQ(result.status, 2);
  EXPECT_NE(result.output.find("cannot open"), std::string::npos) << result.output;
  result = test::run_lapmesh("operators " + test::test_mesh("hand_lowres.obj") +
                             " --laplacian fancy --out " + (dir / "o"));
  EXPECT_EQ(result.status, 2);
  EXPECT_NE(result.output.find("unknown Laplacian 'fancy'"), std::string::npos) << result.output;
  result = test::run_lapmesh("info " + test::test_mesh("hand_lowres.obj") + " --jsn");
  EXPECT_EQ(result.status, 2);
  EXPECT_NE(result.output.find("unknown option --jsn"), std::string::npos) << result.output;
  result = test::run_lapmesh("frobnicate");
  EXPECT_EQ(result.status, 2);
}

TEST(Cli, HelpAndVersionPrintOnStdoutAndExit0) {
  // run_lapmesh captures stdout and stderr; with stdout discarded nothing may be left.
  for (const char* arguments : {"--version", "--help", "serve --help", "edit -h"}) {
    const auto quiet = test::run_lapmesh(std::string(arguments) + " >/dev/null");
    EXPECT_EQ(quiet.status, 0) << arguments;
    EXPECT_EQ(quiet.output, "") << arguments;
  }
  auto result = test::run_lapmesh("--version");
  EXPECT_EQ(result.status, 0);
  EXPECT_EQ(result.output, std::string("lapmesh ") + lapmesh::kVersion + "\n");
  result = test::run_lapmesh("--help");
  EXPECT_EQ(result.status, 0);
  for (const char* command :
       {"info", "operators", "convert", "filter", "serve", "edit", "spectrum"})
    EXPECT_NE(result.output.find(std::string("lapmesh ") + command + " "), std::string::npos)
        << command;
  for (const char* command : {"info", "serve", "filter", "spectrum"}) {
    result = test::run_lapmesh(std::string(command) + " --help");
    EXPECT_EQ(result.status, 0) << command;
    EXPECT_EQ(result.output.rfind(std::string("usage: lapmesh ") + command + " ", 0), 0u)
        << result.output;
  }
}

TEST(Cli, AFailedWriteIsAnIoErrorWithStatus1NotTheUsage) {
  // /dev/full accepts the open and fails the write with ENOSPC, as a full disk does.
  test::TempDir dir;
  std::filesystem::create_symlink("/dev/full", dir / "out.obj");
  const auto result =
      test::run_lapmesh("convert " + test::test_mesh("hand_lowres.obj") + " " + (dir / "out.obj"));
  EXPECT_EQ(result.status, 1) << result.output;
  EXPECT_NE(result.output.find("error: failed writing"), std::string::npos) << result.output;
  EXPECT_EQ(result.output.find("usage:"), std::string::npos) << result.output;
}

TEST(PrintableUtf8, KeepsTextAndEscapesEverythingElse) {
  EXPECT_EQ(printable_utf8("plain, \"quoted\" \\ text"), "plain, \"quoted\" \\ text");
  EXPECT_EQ(printable_utf8("caf\xc3\xa9 \xe6\x97\xa5 \xf0\x9f\x99\x82"),
            "caf\xc3\xa9 \xe6\x97\xa5 \xf0\x9f\x99\x82");
  EXPECT_EQ(printable_utf8("\xff"), "\\xff");
  EXPECT_EQ(printable_utf8("\xc0\xaf"), "\\xc0\\xaf");                    // overlong "/"
  EXPECT_EQ(printable_utf8("\xe0\x80\xaf"), "\\xe0\\x80\\xaf");           // overlong, 3 bytes
  EXPECT_EQ(printable_utf8("\xed\xa0\x80"), "\\xed\\xa0\\x80");           // a surrogate
  EXPECT_EQ(printable_utf8("\xf4\x90\x80\x80"), "\\xf4\\x90\\x80\\x80");  // beyond U+10FFFF
  EXPECT_EQ(printable_utf8("\xe6\x97"), "\\xe6\\x97");                    // cut short
  EXPECT_EQ(printable_utf8("\xc2\x9b"), "\\xc2\\x9b");                    // C1 control (CSI)
  EXPECT_EQ(printable_utf8(std::string("a\0b\x1b[2J\x7f\n", 9)), "a\\x00b\\x1b[2J\\x7f\\x0a");
  // Whatever the input, the output is valid JSON text.
  std::string all;
  for (int c = 0; c < 256; ++c) all += static_cast<char>(c);
  EXPECT_NO_THROW(nlohmann::json(printable_utf8(all)).dump());
}

TEST(Cli, ErrorMessagesEscapeInvalidAndControlBytes) {
  // The reader quotes the token it could not read; raw, it would reach the terminal.
  test::TempDir dir;
  {
    std::ofstream(dir / "bad.obj", std::ios::binary)
        << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \x8d\x8e\x1b[2J\n";
  }
  const auto result = test::run_lapmesh("info " + (dir / "bad.obj"));
  EXPECT_EQ(result.status, 2);
  EXPECT_NE(result.output.find("malformed face index '\\x8d\\x8e\\x1b[2J'"), std::string::npos)
      << result.output;
  for (char c : result.output) {
    const auto byte = static_cast<unsigned char>(c);
    EXPECT_TRUE(byte == '\n' || (byte >= 0x20 && byte < 0x7f)) << "raw byte " << int(byte);
  }
}

}  // namespace
}  // namespace lapmesh
