#pragma once
// Paths and small helpers shared by the tests.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <Eigen/Dense>

#include "lapmesh/clean.h"
#include "lapmesh/error.h"
#include "lapmesh/io/read_mesh.h"
#include "lapmesh/laplacian.h"
#include "lapmesh/mass.h"
#include "lapmesh/operators.h"
#include "lapmesh/primitives.h"
#include "lapmesh/spectrum.h"

namespace lapmesh::test {

// A path the test run passes in the environment (tests/CMakeLists.txt sets LAPMESH_SOURCE_DIR,
// LAPMESH_TEST_DATA_DIR and, for the CLI tests, LAPMESH_BINARY on every CTest entry), rather
// than compiled in: objects that name no checkout path are shared through ccache by every
// worktree and clone. Throws, naming the variable, when it is not set.
inline std::string environment_path(const char* name) {
  const char* value = std::getenv(name);
  if (value == nullptr || *value == '\0')
    throw std::runtime_error(std::string(name) +
                             " is not set: run the tests through ctest (ctest --test-dir build), "
                             "or set it as tests/CMakeLists.txt does");
  return value;
}

// The repository's tests/data and the repository itself.
inline std::string test_data_dir() { return environment_path("LAPMESH_TEST_DATA_DIR"); }
inline std::string source_dir() { return environment_path("LAPMESH_SOURCE_DIR"); }

inline std::string test_mesh(const std::string& name) {
  return test_data_dir() + "/meshes/" + name;
}

// A test mesh read and cleaned (the vertex ids the service and the CLI work in).
inline Mesh clean_test_mesh(const std::string& name) {
  return clean_mesh(read_mesh_file(test_mesh(name)));
}

inline double max_abs(const Eigen::MatrixXd& m) { return m.cwiseAbs().maxCoeff(); }

// The largest distance between corresponding rows.
inline double max_distance(const Eigen::MatrixX3d& a, const Eigen::MatrixX3d& b) {
  return (a - b).rowwise().norm().maxCoeff();
}

// The first k eigenpairs by a dense generalised solve, independent of the sparse eigensolver.
inline Eigenbasis dense_eigenbasis(const Mesh& mesh, LaplacianKind kind, int k) {
  Eigenbasis basis;
  basis.laplacian = kind;
  basis.mass_kind = MassKind::voronoi;
  const LaplaceOperators ops =
      laplace_operators(kind, MassKind::voronoi, mesh.positions, mesh.triangles);
  basis.mass = ops.mass;
  const Eigen::MatrixXd L(ops.laplacian);
  const Eigen::MatrixXd M(basis.mass.asDiagonal());
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> solver(L, M);
  basis.eigenvalues = solver.eigenvalues().head(k);
  basis.vectors = solver.eigenvectors().leftCols(k);
  return basis;
}

inline std::string reference_file(const std::string& name) {
  return test_data_dir() + "/reference/" + name;
}

inline const nlohmann::json& reference_json() {
  static const nlohmann::json json =
      nlohmann::json::parse(read_file_bytes(reference_file("reference.json")));
  return json;
}

// A fresh empty directory under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "lapmesh-test-XXXXXX").string();
    path_ = mkdtemp(pattern.data());
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int status;
  std::string output;  // stdout and stderr together
};

// Runs a shell command line; returns its exit status (128 + signal when killed) and output.
inline CommandResult run_command(const std::string& command_line) {
  const std::string command = command_line + " 2>&1";
  CommandResult result{-1, {}};
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer;
  size_t got;
  while ((got = fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    result.output.append(buffer.data(), got);
  const int status = pclose(pipe);
  result.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

// The message of the ParameterError that call() throws, or "(no ParameterError)".
template <class Call>
std::string parameter_error_of(Call call) {
  try {
    call();
  } catch (const ParameterError& e) {
    return e.what();
  }
  return "(no ParameterError)";
}

// A closed, irregular test surface: icosphere(2) with each vertex's radius scaled by 1 +- 5 %.
inline Mesh bumpy_sphere(unsigned seed) {
  Mesh mesh = icosphere(2);
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> noise(-0.05, 0.05);
  for (int v = 0; v < mesh.vertex_count(); ++v) mesh.positions.row(v) *= 1.0 + noise(random);
  return mesh;
}

}  // namespace lapmesh::test
