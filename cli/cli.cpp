#include "cli/cli.h"

#include <cstdio>
#include <utility>

#include "lapmesh/clean.h"
#include "lapmesh/error.h"
#include "lapmesh/io/read_mesh.h"
#include "requests/requests.h"

namespace lapmesh::cli {

Args::Args(std::vector<std::string> tokens)
    : tokens_(std::move(tokens)), used_(tokens_.size(), 0) {}

bool Args::flag(std::string_view name) {
  for (size_t i = 0; i < tokens_.size(); ++i)
    if (!used_[i] && tokens_[i] == name) {
      used_[i] = 1;
      return true;
    }
  return false;
}

std::optional<std::string> Args::option(std::string_view name) {
  std::vector<std::string> values = repeated_option(name);
  if (values.size() > 1) throw ParameterError(std::string(name) + " given more than once");
  if (values.empty()) return std::nullopt;
  return values.front();
}

std::vector<std::string> Args::repeated_option(std::string_view name) {
  std::vector<std::string> values;
  const std::string with_equals = std::string(name) + "=";
  for (size_t i = 0; i < tokens_.size(); ++i) {
    if (used_[i]) continue;
    if (tokens_[i] == name) {
      if (i + 1 >= tokens_.size()) throw ParameterError(std::string(name) + " needs a value");
      used_[i] = used_[i + 1] = 1;
      values.push_back(tokens_[i + 1]);
      ++i;
    } else if (tokens_[i].rfind(with_equals, 0) == 0) {
      used_[i] = 1;
      values.push_back(tokens_[i].substr(with_equals.size()));
    }
  }
  return values;
}

bool Args::given(std::string_view name) const {
  const std::string with_equals = std::string(name) + "=";
  for (size_t i = 0; i < tokens_.size(); ++i)
    if (!used_[i] && (tokens_[i] == name || tokens_[i].rfind(with_equals, 0) == 0)) return true;
  return false;
}

std::optional<int> Args::int_option(std::string_view name) {
  auto value = option(name);
  if (!value) return std::nullopt;
  return parse_int(*value, name);
}

std::optional<double> Args::double_option(std::string_view name) {
  auto value = option(name);
  if (!value) return std::nullopt;
  return parse_double(*value, name);
}

std::vector<std::string> Args::positionals(const std::vector<std::string>& names) {
  std::vector<std::string> values;
  for (size_t i = 0; i < tokens_.size(); ++i) {
    if (used_[i]) continue;
    if (tokens_[i].size() > 2 && tokens_[i].rfind("--", 0) == 0)
      throw ParameterError("unknown option " + tokens_[i]);
    values.push_back(tokens_[i]);
    used_[i] = 1;
  }
  if (values.size() != names.size()) {
    std::string expected;
    for (const std::string& name : names) expected += " " + name;
    throw ParameterError("expected" + (expected.empty() ? std::string(" no arguments") : expected) +
                         ", got " + std::to_string(values.size()) + " argument(s)");
  }
  return values;
}

LoadedMesh load_mesh(const std::string& path, const WeldOptions& weld) {
  Mesh raw = read_mesh_file(path);
  CleaningStats stats;
  LoadedMesh loaded;
  loaded.mesh = clean_mesh(std::move(raw), &stats, weld);
  loaded.report = mesh_report(loaded.mesh, stats);
  return loaded;
}

WeldOptions weld_option(Args& args) {
  return requests::parse_weld(args.option("--weld").value_or("exact"), "--weld");
}

void print_progress(const char* what, double fraction) {
  std::fprintf(stderr, "%s: %3.0f%%\n", what, 100.0 * fraction);
}

std::filesystem::path binary_dir() {
  std::error_code error;
  const std::filesystem::path binary = std::filesystem::read_symlink("/proc/self/exe", error);
  return error ? std::filesystem::current_path() : binary.parent_path();
}

std::optional<std::filesystem::path> checkout_root(std::string_view marker) {
  std::error_code error;
  for (std::filesystem::path dir = binary_dir();; dir = dir.parent_path()) {
    if (std::filesystem::exists(dir / marker, error)) return dir;
    if (dir == dir.parent_path()) return std::nullopt;
  }
}

}  // namespace lapmesh::cli
