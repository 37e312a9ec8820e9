#include "lapmesh/filters.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <type_traits>
#include <vector>

#include "lapmesh/error.h"
#include "platform/memory.h"

namespace lapmesh {
namespace {

// Products with Phi have only three right-hand columns, which Eigen's own GEMM threading does not
// split (it splits result columns), and they are bound by reading Phi from memory. So the rows
// are cut into fixed blocks, one GEMM each, run in parallel: every thread streams its own part of
// Phi and writes its own rows. Fixed-size blocks (not one per thread) keep the summation order,
// and so the result, independent of the thread count.
constexpr Eigen::Index kRowBlock = 8192;

template <class BlockWork>
void for_each_row_block(Eigen::Index rows, BlockWork work) {
  const Eigen::Index blocks = (rows + kRowBlock - 1) / kRowBlock;
#pragma omp parallel for schedule(static)
  for (Eigen::Index b = 0; b < blocks; ++b) {
    const Eigen::Index first = b * kRowBlock;
    work(b, first, std::min(kRowBlock, rows - first));
  }
}

// Rows [first, first + rows) of `out` = those rows of Phi's first `keep` columns times the first
// `keep` rows of `weights`. Eigen's GEMM packs that block of Phi into a buffer first, a second
// pass over the largest data of the product; here each column of Phi is read once and adds its
// share to all three coordinates while the block's output stays in cache. Each entry is summed
// over the columns in order from zero, as Eigen's GEMM kernel sums it (without FMA, as this build
// is), so the answers keep their bits (tests/core/test_filters.cpp compares the two; only a block
// of one row, n = 1 mod 8192, which Eigen multiplies as a vector, may differ in a last bit).
// A float32 Phi (Scalar float) is widened entry by entry (exactly: float * double is a double
// product), so the sums are those of its widened copy. `out` need not be initialised: the first
// column writes each entry (0 + its product, the sum's first step) instead of a zero fill first.
template <class Scalar>
void basis_product(const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& vectors,
                   Eigen::Index first, Eigen::Index rows, Eigen::Index keep,
                   const Eigen::MatrixX3d& weights, Eigen::MatrixX3d& out) {
  double* __restrict x = out.col(0).data() + first;
  double* __restrict y = out.col(1).data() + first;
  double* __restrict z = out.col(2).data() + first;
  {
    // keep >= 1 (lowpass_filter checks it). 0.0 + p: the same bits as the sum from zero (a
    // product of -0 becomes +0 there too).
    const Scalar* __restrict phi = vectors.col(0).data() + first;
    const double wx = weights(0, 0), wy = weights(0, 1), wz = weights(0, 2);
    for (Eigen::Index r = 0; r < rows; ++r) {
      x[r] = 0.0 + phi[r] * wx;
      y[r] = 0.0 + phi[r] * wy;
      z[r] = 0.0 + phi[r] * wz;
    }
  }
  // Then four columns at a time: each entry is read and written once per four columns, the four
  // products still added one after the other in column order (the same bits).
  Eigen::Index j = 1;
  for (; j + 4 <= keep; j += 4) {
    const Scalar* __restrict p0 = vectors.col(j).data() + first;
    const Scalar* __restrict p1 = vectors.col(j + 1).data() + first;
    const Scalar* __restrict p2 = vectors.col(j + 2).data() + first;
    const Scalar* __restrict p3 = vectors.col(j + 3).data() + first;
    const double x0 = weights(j, 0), x1 = weights(j + 1, 0), x2 = weights(j + 2, 0),
                 x3 = weights(j + 3, 0);
    const double y0 = weights(j, 1), y1 = weights(j + 1, 1), y2 = weights(j + 2, 1),
                 y3 = weights(j + 3, 1);
    const double z0 = weights(j, 2), z1 = weights(j + 1, 2), z2 = weights(j + 2, 2),
                 z3 = weights(j + 3, 2);
    for (Eigen::Index r = 0; r < rows; ++r) {
      double sx = x[r], sy = y[r], sz = z[r];
      sx += p0[r] * x0;
      sy += p0[r] * y0;
      sz += p0[r] * z0;
      sx += p1[r] * x1;
      sy += p1[r] * y1;
      sz += p1[r] * z1;
      sx += p2[r] * x2;
      sy += p2[r] * y2;
      sz += p2[r] * z2;
      sx += p3[r] * x3;
      sy += p3[r] * y3;
      sz += p3[r] * z3;
      x[r] = sx;
      y[r] = sy;
      z[r] = sz;
    }
  }
  for (; j < keep; ++j) {
    const Scalar* __restrict phi = vectors.col(j).data() + first;
    const double wx = weights(j, 0), wy = weights(j, 1), wz = weights(j, 2);
    for (Eigen::Index r = 0; r < rows; ++r) {
      x[r] += phi[r] * wx;
      y[r] += phi[r] * wy;
      z[r] += phi[r] * wz;
    }
  }
}

// Calls work(Phi) on the basis's vectors as held, float64 or float32 (Eigenbasis::precision).
template <class Work>
decltype(auto) on_vectors(const Eigenbasis& basis, Work&& work) {
  if (basis.precision() == BasisPrecision::float32) return work(basis.vectors_float32);
  return work(basis.vectors);
}

// A block of Phi as a double expression for Eigen's products: float32 entries widened as they are
// read (a temporary of the block's size, not of Phi).
template <class Block>
auto as_double(const Block& block) {
  if constexpr (std::is_same_v<typename Block::Scalar, double>)
    return block;
  else
    return block.template cast<double>();
}

void check_basis(const Eigenbasis& basis) {
  if (basis.size() < 1 || basis.vector_count() != basis.size() ||
      basis.mass.size() != basis.vertex_count())
    throw ParameterError(
        "the eigenbasis is empty or inconsistent (" + std::to_string(basis.vertex_count()) + " x " +
        std::to_string(basis.vector_count()) + " vectors, " + std::to_string(basis.size()) +
        " eigenvalues, " + std::to_string(basis.mass.size()) + " masses)");
}

void check_positions(const Eigenbasis& basis, const Eigen::MatrixX3d& positions) {
  if (positions.rows() != basis.vertex_count())
    throw ParameterError("the mesh has " + std::to_string(positions.rows()) +
                         " vertices but the eigenbasis was computed for " +
                         std::to_string(basis.vertex_count()));
}

void check_coefficients(const Eigenbasis& basis, const Eigen::MatrixX3d& coefficients) {
  if (coefficients.rows() != basis.size())
    throw ParameterError("expected " + std::to_string(basis.size()) +
                         " spectral coefficients (one per basis vector), got " +
                         std::to_string(coefficients.rows()));
}

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

}  // namespace

Eigen::MatrixX3d spectral_coefficients(const Eigenbasis& basis, const Eigen::MatrixX3d& positions) {
  check_basis(basis);
  check_positions(basis, positions);
  const Eigen::Index n = positions.rows(), k = basis.size();
  const Eigen::Index blocks = (n + kRowBlock - 1) / kRowBlock;
  std::vector<Eigen::MatrixX3d> partial(static_cast<size_t>(blocks));
  for_each_row_block(n, [&](Eigen::Index b, Eigen::Index first, Eigen::Index rows) {
    const Eigen::MatrixX3d weighted =
        basis.mass.segment(first, rows).asDiagonal() * positions.middleRows(first, rows);
    on_vectors(basis, [&](const auto& phi) {
      partial[b].noalias() = as_double(phi.middleRows(first, rows)).transpose() * weighted;
    });
  });
  Eigen::MatrixX3d coefficients = Eigen::MatrixX3d::Zero(k, 3);
  for (const Eigen::MatrixX3d& part : partial) coefficients += part;
  return coefficients;
}

Eigen::MatrixX3d lowpass_filter(const Eigenbasis& basis, const Eigen::MatrixX3d& coefficients,
                                int keep) {
  check_basis(basis);
  check_coefficients(basis, coefficients);
  if (keep < 1 || keep > basis.size())
    throw ParameterError(
        "low-pass: the number of frequencies kept must be between 1 and the "
        "basis size " +
        std::to_string(basis.size()) + ", got " + std::to_string(keep));
  // Fresh and written once: on huge pages before its first touch (platform/memory.h), where the
  // first touch of small pages costs more than the product itself.
  Eigen::MatrixX3d filtered(basis.vertex_count(), 3);
  advise_huge_pages(filtered.data(), sizeof(double) * static_cast<std::size_t>(filtered.size()));
  for_each_row_block(filtered.rows(), [&](Eigen::Index, Eigen::Index first, Eigen::Index rows) {
    on_vectors(basis, [&](const auto& phi) {
      basis_product(phi, first, rows, keep, coefficients, filtered);
    });
  });
  return filtered;
}

Eigen::MatrixX3d transfer_filter(const Eigenbasis& basis, const Eigen::MatrixX3d& positions,
                                 const Eigen::MatrixX3d& coefficients,
                                 const Eigen::VectorXd& gains) {
  check_basis(basis);
  check_positions(basis, positions);
  check_coefficients(basis, coefficients);
  if (gains.size() > basis.size())
    throw ParameterError("transfer filter: " + std::to_string(gains.size()) +
                         " gains given but the eigenbasis has only " +
                         std::to_string(basis.size()) + " frequencies");
  for (Eigen::Index i = 0; i < gains.size(); ++i)
    if (!std::isfinite(gains[i]))
      throw ParameterError("transfer filter: gain " + std::to_string(i) +
                           " is not a finite number");

  // The change (g - 1) c, applied run by run over the frequencies whose gain is not 1, so a
  // band-reject of a few frequencies reads only those few columns of Phi.
  const Eigen::MatrixX3d change =
      (gains.array() - 1.0).matrix().asDiagonal() * coefficients.topRows(gains.size());
  struct Run {
    Eigen::Index first, count;
  };
  std::vector<Run> runs;
  for (Eigen::Index i = 0; i < gains.size(); ++i) {
    if (gains[i] == 1.0) continue;
    if (!runs.empty() && runs.back().first + runs.back().count == i)
      ++runs.back().count;
    else
      runs.push_back({i, 1});
  }

  // Allocated, advised onto huge pages (as lowpass_filter's), then written.
  Eigen::MatrixX3d filtered(positions.rows(), 3);
  advise_huge_pages(filtered.data(), sizeof(double) * static_cast<std::size_t>(filtered.size()));
  filtered = positions;
  if (runs.empty()) return filtered;
  for_each_row_block(filtered.rows(), [&](Eigen::Index, Eigen::Index first, Eigen::Index rows) {
    on_vectors(basis, [&](const auto& phi) {
      for (const Run& run : runs)
        filtered.middleRows(first, rows).noalias() +=
            as_double(phi.block(first, run.first, rows, run.count)) *
            change.middleRows(run.first, run.count);
    });
  });
  return filtered;
}

Eigen::VectorXd bandreject_gains(int basis_size, const std::vector<int>& frequencies) {
  Eigen::VectorXd gains = Eigen::VectorXd::Ones(std::max(basis_size, 0));
  for (int i : frequencies) {
    if (i < 0 || i >= basis_size)
      throw ParameterError("band-reject: frequency " + std::to_string(i) +
                           " is out of range; the eigenbasis has " + std::to_string(basis_size) +
                           " (0 to " + std::to_string(basis_size - 1) + ")");
    gains[i] = 0.0;
  }
  return gains;
}

Eigen::VectorXd heat_gains(const Eigen::VectorXd& eigenvalues, double t) {
  if (!(t >= 0.0) || !std::isfinite(t))
    throw ParameterError("heat filter: the time t must be a finite number >= 0, got " + number(t));
  return (-t * eigenvalues.array()).exp().matrix();
}

Eigen::VectorXd gains_of_eigenvalues(const Eigen::VectorXd& eigenvalues,
                                     const std::function<double(double)>& gain) {
  Eigen::VectorXd gains(eigenvalues.size());
  for (Eigen::Index i = 0; i < eigenvalues.size(); ++i) {
    gains[i] = gain(eigenvalues[i]);
    if (!std::isfinite(gains[i]))
      throw ParameterError("transfer function: the gain at eigenvalue " + number(eigenvalues[i]) +
                           " (frequency " + std::to_string(i) + ") is not a finite number");
  }
  return gains;
}

}  // namespace lapmesh
