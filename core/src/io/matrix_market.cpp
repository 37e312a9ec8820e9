#include "lapmesh/io/matrix_market.h"

#include <charconv>
#include <cstdio>
#include <sstream>
#include <vector>

#include "lapmesh/error.h"

namespace lapmesh {

std::string write_matrix_market(const Eigen::SparseMatrix<double>& matrix) {
  std::string out = "%%MatrixMarket matrix coordinate real general\n";
  char buffer[96];
  int len = std::snprintf(
      buffer, sizeof buffer, "%lld %lld %lld\n", static_cast<long long>(matrix.rows()),
      static_cast<long long>(matrix.cols()), static_cast<long long>(matrix.nonZeros()));
  out.append(buffer, static_cast<size_t>(len));
  out.reserve(out.size() + static_cast<size_t>(matrix.nonZeros()) * 40);
  for (int col = 0; col < matrix.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(matrix, col); it; ++it) {
      len = std::snprintf(buffer, sizeof buffer, "%lld %d %.17g\n",
                          static_cast<long long>(it.row()) + 1, col + 1, it.value());
      out.append(buffer, static_cast<size_t>(len));
    }
  return out;
}

Eigen::SparseMatrix<double> read_matrix_market(std::string_view text) {
  std::istringstream in{std::string(text)};
  std::string banner;
  std::getline(in, banner);
  if (banner.rfind("%%MatrixMarket matrix coordinate real", 0) != 0)
    throw InputError("Matrix Market: expected a real coordinate matrix, found '" + banner + "'");
  const bool symmetric = banner.find("symmetric") != std::string::npos;
  std::string line;
  while (std::getline(in, line) && (line.empty() || line[0] == '%')) {
  }
  long long rows = 0, cols = 0, entries = 0;
  if (std::sscanf(line.c_str(), "%lld %lld %lld", &rows, &cols, &entries) != 3 || rows < 0 ||
      cols < 0 || entries < 0)
    throw InputError("Matrix Market: malformed size line '" + line + "'");
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(static_cast<size_t>(symmetric ? 2 * entries : entries));
  for (long long e = 0; e < entries; ++e) {
    long long i = 0, j = 0;
    double value = 0;
    if (!(in >> i >> j >> value) || i < 1 || j < 1 || i > rows || j > cols)
      throw InputError("Matrix Market: malformed entry " + std::to_string(e + 1));
    triplets.emplace_back(i - 1, j - 1, value);
    if (symmetric && i != j) triplets.emplace_back(j - 1, i - 1, value);
  }
  Eigen::SparseMatrix<double> matrix(rows, cols);
  matrix.setFromTriplets(triplets.begin(), triplets.end());
  return matrix;
}

}  // namespace lapmesh
