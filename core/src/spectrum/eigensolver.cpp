#include "spectrum/eigensolver.h"

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Eigenvalues>

#include "spectrum/blas.h"

namespace lapmesh {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using SparseMatrix = Eigen::SparseMatrix<double>;

// The rounding floor of a residual, in units of eps ||A||: a margin for the rounding a sparse
// product accumulates over its terms and for the errors the vectors it is applied to carry.
constexpr double kRoundingMargin = 1e3;

}  // namespace

ResidualTolerance::ResidualTolerance(const SparseMatrix& L, const VectorXd& inv_sqrt_mass,
                                     double sigma)
    : spectrum_scale_(std::abs(sigma)) {
  double gershgorin = 0;
  for (Index j = 0; j < L.outerSize(); ++j) {
    double column = 0;
    for (SparseMatrix::InnerIterator it(L, j); it; ++it)
      column += std::abs(it.value()) * inv_sqrt_mass[it.row()];
    gershgorin = std::max(gershgorin, column * inv_sqrt_mass[j]);
  }
  rounding_ = kRoundingMargin * std::numeric_limits<double>::epsilon() * gershgorin;
}

// Columns in parallel: L is column-major and symmetric, so each column of Y is a scatter over
// L's columns with no shared writes.
void apply_scaled_laplacian(const SparseMatrix& L, const VectorXd& inv_sqrt_mass,
                            const Eigen::Ref<const MatrixXd>& X, Eigen::Ref<MatrixXd> Y) {
  const Index n = L.rows();
#pragma omp parallel for schedule(static)
  for (Index c = 0; c < X.cols(); ++c) {
    double* y = Y.col(c).data();
    std::fill(y, y + n, 0.0);
    const double* x = X.col(c).data();
    for (Index j = 0; j < n; ++j) {
      const double xj = x[j] * inv_sqrt_mass[j];
      for (SparseMatrix::InnerIterator it(L, j); it; ++it) y[it.row()] += it.value() * xj;
    }
    for (Index i = 0; i < n; ++i) y[i] *= inv_sqrt_mass[i];
  }
}

ShiftInvert::ShiftInvert(const SparseMatrix& L, const VectorXd& mass, double sigma)
    : sqrt_mass_(mass.cwiseSqrt()) {
  SparseMatrix shifted = L;
  for (Index i = 0; i < L.rows(); ++i) shifted.coeffRef(i, i) -= sigma * mass[i];
  shifted.makeCompressed();
  try {
    // Minimum degree (AMD), not nested dissection: on the 139k bunny METIS' factor is a quarter
    // smaller and the solves that much cheaper, but its serial ordering costs as much as they
    // save at k <= 200 (docs/eigenbasis.md).
    cholesky_ = std::make_unique<SparseCholesky>(shifted);
  } catch (const NotPositiveDefinite&) {
    // A pivot rounded to <= 0 on a nearly singular shift: LDL^T does not need it positive.
    ldlt_.compute(shifted);
    if (ldlt_.info() != Eigen::Success)
      throw SolverError("spectrum: factorising L - sigma M failed");
  }
}

void ShiftInvert::apply(const Eigen::Ref<const MatrixXd>& X, Eigen::Ref<MatrixXd> Y) const {
  Y = sqrt_mass_.asDiagonal() * X;
  if (cholesky_)
    cholesky_->solve_in_place(Y);
  else
    Y = ldlt_.solve(MatrixXd(Y));
  Y = sqrt_mass_.asDiagonal() * Y;
}

NullSpace::NullSpace(const SparseMatrix& L, const VectorXd& mass) {
  const Index n = L.rows();
  std::vector<int> parent(static_cast<size_t>(n));
  for (Index v = 0; v < n; ++v) parent[v] = static_cast<int>(v);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (Index j = 0; j < L.outerSize(); ++j)
    for (SparseMatrix::InnerIterator it(L, j); it; ++it)
      if (it.row() != j && it.value() != 0) {
        const int a = find(static_cast<int>(it.row())), b = find(static_cast<int>(j));
        parent[std::max(a, b)] = std::min(a, b);  // the lowest vertex stays the root
      }
  component_.resize(static_cast<size_t>(n));
  std::vector<int> number(static_cast<size_t>(n), -1);
  std::vector<double> area;
  for (Index v = 0; v < n; ++v) {
    const int root = find(static_cast<int>(v));
    if (number[root] < 0) {
      number[root] = static_cast<int>(area.size());
      area.push_back(0.0);
    }
    component_[v] = number[root];
    area[number[root]] += mass[v];
  }
  count_ = static_cast<Index>(area.size());
  value_.resize(n);
  for (Index v = 0; v < n; ++v) value_[v] = std::sqrt(mass[v] / area[component_[v]]);
}

void NullSpace::write(Eigen::Ref<MatrixXd> out) const {
  out.setZero();
  for (Index v = 0; v < value_.size(); ++v)
    if (component_[v] < out.cols()) out(v, component_[v]) = value_[v];
}

void NullSpace::project_out(Eigen::Ref<MatrixXd> X) const {
#pragma omp parallel for schedule(static)
  for (Index c = 0; c < X.cols(); ++c) {
    std::vector<double> dot(static_cast<size_t>(count_), 0.0);
    for (Index v = 0; v < X.rows(); ++v) dot[component_[v]] += value_[v] * X(v, c);
    for (Index v = 0; v < X.rows(); ++v) X(v, c) -= value_[v] * dot[component_[v]];
  }
}

Index orthonormal_range(Eigen::Ref<MatrixXd> W, double floor, MatrixXd& R,
                        Eigen::Ref<MatrixXd> scratch) {
  const MatrixXd gram = product_tn(W, W);
  Eigen::SelfAdjointEigenSolver<MatrixXd> eig(gram);
  std::vector<Index> keep;
  for (Index i = gram.rows() - 1; i >= 0; --i)
    if (eig.eigenvalues()[i] > floor) keep.push_back(i);
  const Index rank = static_cast<Index>(keep.size());
  MatrixXd transform(W.cols(), rank);
  R.resize(rank, W.cols());
  for (Index j = 0; j < rank; ++j) {
    const Index column = keep[static_cast<size_t>(j)];
    const double root = std::sqrt(eig.eigenvalues()[column]);
    transform.col(j) = eig.eigenvectors().col(column) / root;
    R.row(j) = root * eig.eigenvectors().col(column).transpose();
  }
  if (rank > 0) {
    gemm(false, W, transform, 1.0, 0.0, scratch.leftCols(rank));
    W.leftCols(rank) = scratch.leftCols(rank);
  }
  return rank;
}

VectorXd rayleigh_ritz(const SparseMatrix& L, const VectorXd& inv_sqrt_mass, Eigen::Ref<MatrixXd> W,
                       Eigen::Ref<MatrixXd> scratch) {
  apply_scaled_laplacian(L, inv_sqrt_mass, W, scratch);
  MatrixXd projected = product_tn(W, scratch);
  projected = 0.5 * (projected + projected.transpose()).eval();
  Eigen::SelfAdjointEigenSolver<MatrixXd> eig(projected);
  multiply_in_place(W, eig.eigenvectors());
  return eig.eigenvalues();
}

}  // namespace lapmesh
