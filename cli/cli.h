#pragma once
// Command-line plumbing shared by the lapmesh subcommands.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "lapmesh/clean.h"
#include "lapmesh/mesh.h"
#include "lapmesh/report.h"
#include "requests/fields.h"

namespace lapmesh::cli {

// Arguments after the subcommand name. Options are "--name value" or "--name=value"; every
// token must be used by the command, so a typo is an error rather than silently ignored. A
// request's options are read through requests::OptionFields (the request layer's names).
class Args : public requests::Options {
 public:
  explicit Args(std::vector<std::string> tokens);

  bool flag(std::string_view name);
  std::optional<std::string> option(std::string_view name) override;
  std::vector<std::string> repeated_option(std::string_view name) override;
  bool given(std::string_view name) const override;
  // Typed options; malformed values are ParameterErrors naming the option.
  std::optional<int> int_option(std::string_view name);
  std::optional<double> double_option(std::string_view name);
  // The remaining tokens, which must be exactly `count` positionals named by `names`.
  std::vector<std::string> positionals(const std::vector<std::string>& names);

 private:
  std::vector<std::string> tokens_;
  std::vector<char> used_;
};

using requests::parse_double;
using requests::parse_int;

struct LoadedMesh {
  Mesh mesh;  // welded and cleaned
  MeshReport report;
};
// Reads, validates, welds and cleans a mesh file.
LoadedMesh load_mesh(const std::string& path, const WeldOptions& weld);
// Every command that reads a mesh takes --weld exact|off|TOLERANCE (requests::parse_weld).
WeldOptions weld_option(Args& args);

// Progress lines on stderr ("spectrum: 40%"), for long commands.
void print_progress(const char* what, double fraction);

// The nearest directory above the running binary (its own directory first) that holds `marker`,
// such as "web/index.html": the checkout whose build directory the binary is in (build/cli,
// build-asan/bench). Looked up at run time rather than compiled in, so no object names a
// checkout's path and ccache shares them across worktrees and clones. nullopt when none does.
std::optional<std::filesystem::path> checkout_root(std::string_view marker);

// The running binary's directory, for messages.
std::filesystem::path binary_dir();

}  // namespace lapmesh::cli
