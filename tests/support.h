#pragma once
// Paths and small helpers shared by the tests.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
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

inline std::string test_mesh(const std::string& name) {
  return std::string(LAPMESH_TEST_DATA_DIR) + "/meshes/" + name;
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
  return std::string(LAPMESH_TEST_DATA_DIR) + "/reference/" + name;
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
