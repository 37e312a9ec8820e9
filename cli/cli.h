#pragma once
// Command-line plumbing shared by the lapmesh subcommands.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "lapmesh/mesh.h"
#include "lapmesh/report.h"

namespace lapmesh::cli {

// Arguments after the subcommand name. Options are "--name value" or "--name=value"; every
// token must be used by the command, so a typo is an error rather than silently ignored.
class Args {
 public:
  explicit Args(std::vector<std::string> tokens);

  bool flag(std::string_view name);
  std::optional<std::string> option(std::string_view name);
  std::vector<std::string> repeated_option(std::string_view name);
  // Typed options; malformed values are ParameterErrors naming the option.
  std::optional<int> int_option(std::string_view name);
  std::optional<double> double_option(std::string_view name);
  // The remaining tokens, which must be exactly `count` positionals named by `names`.
  std::vector<std::string> positionals(const std::vector<std::string>& names);

 private:
  std::vector<std::string> tokens_;
  std::vector<char> used_;
};

int parse_int(std::string_view text, std::string_view what);
double parse_double(std::string_view text, std::string_view what);

struct LoadedMesh {
  Mesh mesh;  // cleaned
  MeshReport report;
};
// Reads, validates and cleans a mesh file.
LoadedMesh load_mesh(const std::string& path);

// Progress lines on stderr ("spectrum: 40%"), for long commands.
void print_progress(const char* what, double fraction);

}  // namespace lapmesh::cli
