// The server's job-memory estimate (spectrum_job_bytes, server/service.h) against the peak RSS
// of a real spectrum job: `lapmesh spectrum --laplacian robust` on a mesh whose robust
// assembly, which scales with the faces, outgrows the solve, minus the peak of `lapmesh info` on
// the same mesh (the process and the mesh it holds).
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>

#include <fstream>
#include <string>
#include <vector>

#include "cli_support.h"
#include "server/service.h"

namespace lapmesh {
namespace {

// The peak resident set of `lapmesh ARGS` in bytes (its rusage), its output discarded.
long long peak_bytes(std::vector<std::string> args) {
  args.insert(args.begin(), test::lapmesh_binary());
  const pid_t child = fork();
  if (child == 0) {
    const int null = open("/dev/null", O_WRONLY);
    dup2(null, 1);
    dup2(null, 2);
    std::vector<char*> argv;
    for (std::string& arg : args) argv.push_back(arg.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  rusage usage{};
  EXPECT_EQ(wait4(child, &status, 0, &usage), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << args[1];
  return static_cast<long long>(usage.ru_maxrss) * 1024;
}

TEST(JobMemory, RobustEstimateIsWithinAFifthOfTheMeasuredPeak) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer's shadow memory and quarantine change what a job holds";
#endif
  // spot with every face written ten times (F/V = 20: non-manifold edges of 20 faces, which
  // the tufted cover handles): 11,533 vertices, 230,620 faces, k = 10.
  test::TempDir dir;
  const std::string path = dir / "spot_x10.obj";
  {
    std::ifstream in(test::test_mesh("spot.obj"));
    std::string vertices, faces, line;
    while (std::getline(in, line)) {
      if (line.rfind("v ", 0) == 0) vertices += line + "\n";
      if (line.rfind("f ", 0) == 0) faces += line + "\n";
    }
    std::ofstream out(path);
    out << vertices;
    for (int copy = 0; copy < 10; ++copy) out << faces;
  }
  const long long held = peak_bytes({"info", path});
  const long long job = peak_bytes({"spectrum", path, "--laplacian", "robust", "--k", "10",
                                    "--json", dir / "robust.json"}) -
                        held;
  const auto estimate =
      static_cast<long long>(server::spectrum_job_bytes(11533, 230620, 10, LaplacianKind::robust));
  EXPECT_GE(estimate, 0.8 * job) << "estimate " << estimate << ", measured " << job;
  EXPECT_LE(estimate, 1.2 * job) << "estimate " << estimate << ", measured " << job;
  // Without the assembly term the estimate is the solve's alone, about half of what was used.
  EXPECT_LT(
      static_cast<long long>(server::spectrum_job_bytes(11533, 230620, 10, LaplacianKind::cotan)),
      0.8 * job);
}

// The formula of docs/http-api.md#memory worked by hand for n = 100,000: 2 MiB + 8 n bytes x
// (the locked pairs and partial copies, max(2k + 2b, 3k - m/4), + m + b + 2b + b + 69), with the
// solver's shape: b = 8 (from 100,000 vertices at every k), m = 1.25 k within [64, 256] rounded
// down to a multiple of b. k = 10 (m = 64): the end's 2k + 2b = 36; k = 100 (m = 120): the last
// publish's 3k - m/4 = 270; k = 1000 (m = 256): 3k - m/4 = 2936.
TEST(JobMemory, EstimateByHand) {
  const std::size_t fixed = std::size_t{2} << 20;
  const auto estimate = [](int k) {
    return server::spectrum_job_bytes(100'000, 199'996, k, LaplacianKind::cotan);
  };
  EXPECT_EQ(estimate(10), fixed + 800'000 * (36 + 72 + 16 + 8 + 69));
  EXPECT_EQ(estimate(100), fixed + 800'000 * (270 + 128 + 16 + 8 + 69));
  EXPECT_EQ(estimate(1000), fixed + std::size_t{800'000} * (2936 + 264 + 16 + 8 + 69));
}

}  // namespace
}  // namespace lapmesh
