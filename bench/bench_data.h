#pragma once
// Where the benchmarks find the test meshes: LAPMESH_TEST_DATA_DIR when set, else tests/data of
// the checkout whose build directory holds the benchmark (cli::checkout_root), found at run time
// so that no benchmark object names a checkout's path (ccache shares them across worktrees).
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "cli/cli.h"

namespace lapmesh::bench {

inline const std::string& test_data_dir() {
  static const std::string dir = [] {
    if (const char* set = std::getenv("LAPMESH_TEST_DATA_DIR"); set != nullptr && *set != '\0')
      return std::string(set);
    if (const auto root = cli::checkout_root("tests/data/meshes"))
      return (*root / "tests/data").string();
    throw std::runtime_error("no test meshes: no directory above " + cli::binary_dir().string() +
                             " holds tests/data/meshes; set LAPMESH_TEST_DATA_DIR to a "
                             "checkout's tests/data");
  }();
  return dir;
}

}  // namespace lapmesh::bench
