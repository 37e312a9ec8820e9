#pragma once
// Matrix Market coordinate files for sparse operators.
#include <string>
#include <string_view>

#include <Eigen/SparseCore>

namespace lapmesh {

// "%%MatrixMarket matrix coordinate real general", every stored entry written (a symmetric
// matrix in full), 1-based indices, values as %.17g so they read back bit for bit.
std::string write_matrix_market(const Eigen::SparseMatrix<double>& matrix);

// Reads a real coordinate file, "general" or "symmetric" (the lower triangle mirrored).
// Throws InputError on malformed content.
Eigen::SparseMatrix<double> read_matrix_market(std::string_view text);

}  // namespace lapmesh
