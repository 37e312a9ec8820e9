// The same request gives the same bytes on any number of threads (issue 22; docs/eigenbasis.md,
// "Determinism"): `lapmesh` run with OMP_NUM_THREADS=1 and =2 writes the same basis file, the
// same filtered mesh and the same report. Each case reaches a part that splits its work by the
// threads: the BLAS products' parts (k = 120: blocks of 8), CHOLMOD's column groups (k = 30:
// blocks of 4), the robust Laplacian's mean edge length, the filter's blocks, the OBJ reader's
// chunks and the report's parts (nefertiti.obj, 3.6 MB: two chunks on two threads).
#include <gtest/gtest.h>

#include <string>
#include <utility>

#include "cli_support.h"
#include "lapmesh/io/read_mesh.h"

namespace lapmesh {
namespace {

// `lapmesh ARGUMENTS` on `threads` OpenMP threads; ARGUMENTS may name OUT, replaced by a file of
// its own for each thread count (named ending in `extension`), whose bytes are returned (stdout
// when there is no OUT).
std::string output_on(int threads, const std::string& arguments, const std::string& extension,
                      const test::TempDir& dir) {
  const std::string out = dir / ("out" + std::to_string(threads) + extension);
  std::string command = arguments;
  const bool to_file = command.find("OUT") != std::string::npos;
  if (to_file) command.replace(command.find("OUT"), 3, out);
  const auto result = test::run_command("OMP_NUM_THREADS=" + std::to_string(threads) + " " +
                                        test::lapmesh_binary() + " " + command);
  EXPECT_EQ(result.status, 0) << command << ": " << result.output;
  return to_file ? read_file_bytes(out) : result.output;
}

TEST(ThreadCount, SpectrumFilterAndInfoAreTheSameBytesOnOneAndTwoThreads) {
  const std::string spot = test::test_mesh("spot.obj");
  const std::pair<std::string, std::string> cases[] = {
      {"spectrum " + spot + " --k 120 --basis OUT", ".bin"},
      {"filter " + spot + " --type lowpass --k 30 --laplacian robust --out OUT", ".obj"},
      {"info " + test::test_mesh("nefertiti.obj") + " --json", ""}};
  for (const auto& [arguments, extension] : cases) {
    test::TempDir dir;
    const std::string one = output_on(1, arguments, extension, dir),
                      two = output_on(2, arguments, extension, dir);
    EXPECT_FALSE(one.empty()) << arguments;
    EXPECT_TRUE(one == two) << arguments << ": the bytes differ between one and two threads";
  }
}

}  // namespace
}  // namespace lapmesh
