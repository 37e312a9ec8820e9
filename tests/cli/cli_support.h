#pragma once
// Running the lapmesh binary from a test.
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "support.h"

namespace lapmesh::test {

// The lapmesh binary the tests run (LAPMESH_BINARY, set by tests/CMakeLists.txt).
inline std::string lapmesh_binary() { return environment_path("LAPMESH_BINARY"); }

// Runs the lapmesh binary with the given arguments (a shell-quoted string).
inline CommandResult run_lapmesh(const std::string& arguments) {
  return run_command(lapmesh_binary() + " " + arguments);
}

// For each (options, message): `lapmesh COMMAND OPTIONS` must exit 2 and print the message.
inline void expect_cli_errors(const std::string& command,
                              const std::vector<std::pair<std::string, std::string>>& cases) {
  for (const auto& [options, message] : cases) {
    const auto result = run_lapmesh(command + " " + options);
    EXPECT_EQ(result.status, 2) << options;
    EXPECT_NE(result.output.find(message), std::string::npos) << options << ": " << result.output;
  }
}

}  // namespace lapmesh::test
