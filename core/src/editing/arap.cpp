#include "lapmesh/arap.h"

#include <cmath>
#include <limits>
#include <mutex>
#include <optional>
#include <string>

#include <omp.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "editing/editing_internal.h"
#include "lapmesh/error.h"
#include "lapmesh/laplacian.h"

namespace lapmesh {
namespace {

// The rotation R maximising trace(R S), i.e. V U^T for S = U Sigma V^T with the sign of the
// smallest singular pair flipped when that would be a reflection. The SVD is read off the
// closed-form eigen-decomposition of S^T S: v1, v2 = the two leading right singular vectors,
// u_k = S v_k normalised (u2 made orthogonal to u1), and the third pair by cross products, which
// makes both frames proper rotations. A cell whose covariance has rank < 2 (collinear or no
// neighbours) falls back to JacobiSVD.
Eigen::Matrix3d closest_rotation_by_svd(const Eigen::Matrix3d& covariance) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(covariance.transpose() * covariance);  // eigenvalues ascending
  const Eigen::Vector3d v1 = eigen.eigenvectors().col(2), v2 = eigen.eigenvectors().col(1);
  const Eigen::Vector3d u1 = covariance * v1;
  Eigen::Vector3d u2 = covariance * v2;
  const double s1 = u1.norm();
  u2 -= u2.dot(u1) / (s1 * s1) * u1;
  if (!(u2.norm() > 1e-3 * s1)) {
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                                Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d U = svd.matrixU();
    if ((svd.matrixV() * U.transpose()).determinant() < 0) U.col(2) = -U.col(2);
    return svd.matrixV() * U.transpose();
  }
  const Eigen::Vector3d a = u1 / s1, b = u2.normalized();
  return v1 * a.transpose() + v2 * b.transpose() + v1.cross(v2) * a.cross(b).transpose();
}

// The same rotation by Horn's quaternion method, as in QCP (Theobald 2005, Liu et al. 2010):
// for S = sum_j w_j e_j d_j^T, the unit quaternion of the R maximising trace(R S) is the
// eigenvector of the largest eigenvalue of the symmetric 4x4 matrix N(S) below, and that
// eigenvalue is max trace(R S). It is found by Newton's method on N's characteristic polynomial
//   l^4 - 2 |S|_F^2 l^2 - 8 det(S) l + det(N),
// started from `bound` >= the largest root (every root is real, so Newton from above decreases
// monotonically to it; (sum w |e|^2 + sum w |d|^2) / 2 is such a bound, and a tight one for a
// nearly rigid cell), and the eigenvector is the adjugate of N - l I (rank one, v v^T times the
// product of the other eigenvalue gaps): its column of largest diagonal entry. Reflections need
// no special case: a quaternion is always a rotation. No transcendental function, a few Newton
// steps, and accurate to rounding unless the top eigenvalue is (nearly) double, i.e. the cell is
// (nearly) collinear; then the SVD above is used.
Eigen::Matrix3d closest_rotation(const Eigen::Matrix3d& S, double bound) {
  const double xx = S(0, 0), xy = S(0, 1), xz = S(0, 2), yx = S(1, 0), yy = S(1, 1), yz = S(1, 2),
               zx = S(2, 0), zy = S(2, 1), zz = S(2, 2);
  Eigen::Matrix4d N;
  N << xx + yy + zz, yz - zy, zx - xz, xy - yx,  //
      yz - zy, xx - yy - zz, xy + yx, zx + xz,   //
      zx - xz, xy + yx, -xx + yy - zz, yz + zy,  //
      xy - yx, zx + xz, yz + zy, -xx - yy + zz;
  const double c2 = -2 * S.squaredNorm(), c1 = -8 * S.determinant(), c0 = N.determinant();
  double l = bound;
  for (int k = 0; k < 50; ++k) {
    const double l2 = l * l, b = (l2 + c2) * l, a = b + c1;
    const double step = (a * l + c0) / (2 * l2 * l + b + a);
    l -= step;
    if (!(step > 1e-15 * std::abs(l))) break;
  }
  // Adjugate of A = N - l I (symmetric) from the 2x2 minors of its first and last two rows.
  const double a00 = N(0, 0) - l, a01 = N(0, 1), a02 = N(0, 2), a03 = N(0, 3);
  const double a11 = N(1, 1) - l, a12 = N(1, 2), a13 = N(1, 3);
  const double a22 = N(2, 2) - l, a23 = N(2, 3), a33 = N(3, 3) - l;
  const double s0 = a00 * a11 - a01 * a01, s1 = a00 * a12 - a01 * a02, s2 = a00 * a13 - a01 * a03;
  const double s3 = a01 * a12 - a11 * a02, s4 = a01 * a13 - a11 * a03, s5 = a02 * a13 - a12 * a03;
  const double k5 = a22 * a33 - a23 * a23, k4 = a12 * a33 - a13 * a23, k3 = a12 * a23 - a13 * a22;
  const double k2 = a02 * a33 - a03 * a23, k1 = a02 * a23 - a03 * a22, k0 = a02 * a13 - a03 * a12;
  const double d0 = a11 * k5 - a12 * k4 + a13 * k3, d1 = a00 * k5 - a02 * k2 + a03 * k1;
  const double d2 = a03 * s4 - a13 * s2 + a33 * s0, d3 = a02 * s3 - a12 * s1 + a22 * s0;
  int best = 0;
  double top = std::abs(d0);
  if (std::abs(d1) > top) top = std::abs(d1), best = 1;
  if (std::abs(d2) > top) top = std::abs(d2), best = 2;
  if (std::abs(d3) > top) top = std::abs(d3), best = 3;
  if (!(top > 1e-6 * bound * bound * bound)) return closest_rotation_by_svd(S);
  Eigen::Vector4d q;
  switch (best) {
    case 0:
      q << d0, -a01 * k5 + a12 * k2 - a13 * k1, a01 * k4 - a11 * k2 + a13 * k0,
          -a01 * k3 + a11 * k1 - a12 * k0;
      break;
    case 1:
      q << -a01 * k5 + a02 * k4 - a03 * k3, d1, -a00 * k4 + a01 * k2 - a03 * k0,
          a00 * k3 - a01 * k1 + a02 * k0;
      break;
    case 2:
      q << a13 * s5 - a23 * s4 + a33 * s3, -a03 * s5 + a23 * s2 - a33 * s1, d2,
          -a03 * s3 + a13 * s1 - a23 * s0;
      break;
    default:
      q << -a12 * s5 + a22 * s4 - a23 * s3, a02 * s5 - a22 * s2 + a23 * s1,
          -a02 * s4 + a12 * s2 - a23 * s0, d3;
  }
  q.normalize();
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  Eigen::Matrix3d R;
  R << w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y),  //
      2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x),   //
      2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z;
  return R;
}

// Anderson acceleration's history as in Peng et al.'s implementation: the last m differences of
// residuals (dF) and of G values (dG) as columns, and the Gram matrix of the dF columns scaled to
// unit norm, updated by one row and column per step, so that the least squares
// min |f - dF theta| is solved through the m x m normal equations. The vectors are long (3 x the
// free vertices): an update is one pass over them and the extrapolation another, both in fixed
// chunks (cache-sized, split over the threads) whose partial sums are added in chunk order, so
// the result does not depend on the thread count.
class AndersonHistory {
 public:
  AndersonHistory(Eigen::Index size, int capacity, int threads)
      : capacity_(capacity),
        threads_(threads),
        dF_(size, capacity),
        dG_(size, capacity),
        gram_(capacity, capacity),
        norm_(capacity) {}

  // Records the step from (previous_f, previous_g) to (f, g) and writes the extrapolated iterate
  // g - dG theta into `candidate`; false (and the history cleared) when there is none.
  bool extrapolate(const Eigen::MatrixXd& f, const Eigen::MatrixXd& previous_f,
                   const Eigen::MatrixXd& g, const Eigen::MatrixXd& previous_g,
                   Eigen::MatrixXd& candidate) {
    using Vector = Eigen::Map<const Eigen::VectorXd>;
    const Eigen::Index size = f.size();
    const Vector f_(f.data(), size), pf(previous_f.data(), size), g_(g.data(), size),
        pg(previous_g.data(), size);
    const int slot = next_;
    std::vector<int> others;  // the columns kept, each dotted with the new one and with f
    for (int j = 0; j < stored_; ++j)
      if (j != slot) others.push_back(j);
    const int kept = static_cast<int>(others.size());
    const int chunks = static_cast<int>((size + chunk - 1) / chunk);
    Eigen::MatrixXd partial(chunks, 2 + 2 * kept);
#pragma omp parallel for schedule(static) \
    num_threads(threads_) if (threads_ > 1 && size > 4 * chunk)
    for (int c = 0; c < chunks; ++c) {
      const Eigen::Index begin = c * chunk, length = std::min(chunk, size - begin);
      auto df = dF_.col(slot).segment(begin, length);
      df = f_.segment(begin, length) - pf.segment(begin, length);
      dG_.col(slot).segment(begin, length) = g_.segment(begin, length) - pg.segment(begin, length);
      const auto fc = f_.segment(begin, length);
      partial(c, 0) = df.squaredNorm();
      partial(c, 1) = df.dot(fc);
      for (int k = 0; k < kept; ++k) {
        const auto column = dF_.col(others[k]).segment(begin, length);
        partial(c, 2 + 2 * k) = column.dot(df);
        partial(c, 3 + 2 * k) = column.dot(fc);
      }
    }
    Eigen::VectorXd sums(partial.cols());
    for (Eigen::Index k = 0; k < partial.cols(); ++k) {
      sums[k] = 0;
      for (int c = 0; c < chunks; ++c) sums[k] += partial(c, k);
    }
    const double norm = std::sqrt(sums[0]);
    if (!(norm > 0) || !std::isfinite(norm)) {
      clear();  // the new column replaced an old one and cannot be scaled
      return false;
    }
    norm_[slot] = norm;
    gram_(slot, slot) = 1;
    stored_ = std::min(stored_ + 1, capacity_);
    next_ = (next_ + 1) % capacity_;
    Eigen::VectorXd projection(stored_);  // dF^T f, scaled columns
    projection[slot] = sums[1] / norm;
    for (int k = 0; k < kept; ++k) {
      const int j = others[k];
      gram_(slot, j) = gram_(j, slot) = sums[2 + 2 * k] / (norm * norm_[j]);
      projection[j] = sums[3 + 2 * k] / norm_[j];
    }
    const Eigen::VectorXd theta =
        gram_.topLeftCorner(stored_, stored_).completeOrthogonalDecomposition().solve(projection);
    if (!theta.allFinite()) {
      clear();
      return false;
    }
    const Eigen::VectorXd coefficient = theta.cwiseQuotient(norm_.head(stored_));
    candidate.resize(f.rows(), f.cols());
    Eigen::Map<Eigen::VectorXd> out(candidate.data(), size);
#pragma omp parallel for schedule(static) \
    num_threads(threads_) if (threads_ > 1 && size > 4 * chunk)
    for (int c = 0; c < chunks; ++c) {
      const Eigen::Index begin = c * chunk, length = std::min(chunk, size - begin);
      out.segment(begin, length).noalias() =
          g_.segment(begin, length) - dG_.block(begin, 0, length, stored_) * coefficient;
    }
    return true;
  }

  void clear() { stored_ = next_ = 0; }

 private:
  static constexpr Eigen::Index chunk = 4096;
  int capacity_, threads_, stored_ = 0, next_ = 0;
  Eigen::MatrixXd dF_, dG_, gram_;
  Eigen::VectorXd norm_;  // the dF columns' norms (the columns are stored unscaled)
};

}  // namespace

// The active cells are the ROI and its one-ring: the only cells whose edges can deform. Each
// keeps its neighbours, weights and rest edge vectors contiguously for the local step.
// Unknowns of the global step are displacements from rest (as in editing.cpp):
//   L_FF d_F = sum_j w_ij ((R_i + R_j) / 2 - I)(p_i - p_j)  -  L_FH d_H
//            = (R_i a_i + sum_j R_j w_ij (p_i - p_j)) / 2  -  a_i  -  L_FH d_H,
// with a_i = sum_j w_ij (p_i - p_j) computed once.
struct ArapEditor::Impl {
  Eigen::Matrix3Xd
      rest_columns;  // the rest positions, one column per vertex (the loops read vertices)
  detail::VertexRoles roles;
  double scale = 1;  // bounding-box diagonal, for the tolerance

  std::vector<int> cells;       // active vertex ids
  std::vector<int> cell_index;  // per mesh vertex: position in cells, or -1
  std::vector<int> first;       // cells.size() + 1 offsets into the arrays below
  std::vector<int> neighbour;
  std::vector<int> neighbour_cell;  // cell_index[neighbour]
  std::vector<double> weight;
  std::vector<Eigen::Vector3d> rest_edge;  // p_i - p_j
  std::vector<double> rest_norm;           // per cell: sum_j w_ij |p_i - p_j|^2

  std::vector<int> free_cell;                   // per free vertex: its cell
  std::vector<Eigen::Vector3d> edge_sum;        // per free vertex: a_i
  Eigen::SparseMatrix<double> handle_coupling;  // L_FH
  std::unique_ptr<SparseCholesky> factor;

  // The session's own warm start (the two-argument solve), under its mutex.
  std::mutex mutex;
  ArapWarmStart own;

  // Best rotations for `x` (one column per vertex) and the energy they give; `cell_energy` is
  // scratch (summed in cell order, so the energy does not depend on the thread count).
  double local_step(const Eigen::Matrix3Xd& x, std::vector<Eigen::Matrix3d>& rotations,
                    std::vector<double>& cell_energy, int threads) const;
  // The global step's right-hand side for `rotations` into `rhs` (free vertices x 3);
  // `constant` = a + L_FH d_H.
  void global_rhs(const std::vector<Eigen::Matrix3d>& rotations, const Eigen::MatrixXd& constant,
                  Eigen::MatrixXd& rhs, int threads) const;
};

ArapWeights arap_weights(const Mesh& mesh) {
  ArapWeights out;
  out.scale = (mesh.positions.colwise().maxCoeff() - mesh.positions.colwise().minCoeff()).norm();
  // Weights from the cotangent Laplacian's off-diagonal (w_ij = -L_ij), floored.
  Eigen::SparseMatrix<double>& W = out.weights;
  W = cotan_laplacian(mesh.positions, mesh.triangles);
  double total = 0;
  long count = 0;
  for (int k = 0; k < W.outerSize(); ++k)
    for (Eigen::SparseMatrix<double>::InnerIterator it(W, k); it; ++it)
      if (it.row() != it.col()) total += std::abs(it.value()), ++count;
  const double floor = count ? 1e-4 * total / static_cast<double>(count) : 0.0;
  for (int k = 0; k < W.outerSize(); ++k)
    for (Eigen::SparseMatrix<double>::InnerIterator it(W, k); it; ++it)
      if (it.row() != it.col()) it.valueRef() = std::max(-it.value(), floor);
  return out;
}

ArapEditor::ArapEditor(const Mesh& mesh, const EditRegion& region)
    : ArapEditor(mesh, arap_weights(mesh), region) {}

ArapEditor::ArapEditor(const Mesh& mesh, const ArapWeights& weights, const EditRegion& region)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.roles = detail::vertex_roles(mesh, region);
  const int n = mesh.vertex_count();
  if (weights.weights.rows() != n || weights.weights.cols() != n)
    throw ParameterError("the ARAP weights given to the editor are of another mesh");
  const Eigen::SparseMatrix<double>& W = weights.weights;
  detail::check_every_part_is_held(W, s.roles);
  s.rest_columns = mesh.positions.transpose();
  s.scale = weights.scale;

  s.cell_index.assign(n, -1);
  auto add_cell = [&](int v) {
    if (s.cell_index[v] >= 0) return;
    s.cell_index[v] = static_cast<int>(s.cells.size());
    s.cells.push_back(v);
  };
  for (int v : s.roles.roi) {
    add_cell(v);
    for (Eigen::SparseMatrix<double>::InnerIterator it(W, v); it; ++it)
      add_cell(static_cast<int>(it.row()));
  }
  s.first.push_back(0);
  for (int v : s.cells) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(W, v); it; ++it) {
      const int j = static_cast<int>(it.row());
      if (j == v) continue;
      s.neighbour.push_back(j);
      s.neighbour_cell.push_back(s.cell_index[j]);
      s.weight.push_back(it.value());
      s.rest_edge.emplace_back((mesh.positions.row(v) - mesh.positions.row(j)).transpose());
    }
    s.first.push_back(static_cast<int>(s.neighbour.size()));
    double rest_norm = 0;
    for (int e = s.first[s.first.size() - 2]; e < s.first.back(); ++e)
      rest_norm += s.weight[e] * s.rest_edge[e].squaredNorm();
    s.rest_norm.push_back(rest_norm);
  }
  if (s.roles.free.empty()) return;

  // L_w restricted: -w_ij off the diagonal, sum of w_ij on it (the floored weights, so the
  // original diagonal is rebuilt rather than reused).
  const std::vector<int>& free = s.roles.free;
  std::vector<Eigen::Triplet<double>> system, coupling;
  for (size_t f = 0; f < free.size(); ++f) {
    const int c = s.cell_index[free[f]];
    s.free_cell.push_back(c);
    double diagonal = 0;
    Eigen::Vector3d edge_sum = Eigen::Vector3d::Zero();
    for (int e = s.first[c]; e < s.first[c + 1]; ++e) {
      const int j = s.neighbour[e];
      diagonal += s.weight[e];
      edge_sum += s.weight[e] * s.rest_edge[e];
      if (s.roles.free_index[j] >= 0)
        system.emplace_back(static_cast<int>(f), s.roles.free_index[j], -s.weight[e]);
      else if (s.roles.handle_index[j] >= 0)
        coupling.emplace_back(static_cast<int>(f), s.roles.handle_index[j], -s.weight[e]);
    }
    system.emplace_back(static_cast<int>(f), static_cast<int>(f), diagonal);
    s.edge_sum.push_back(edge_sum);
  }
  const auto F = static_cast<Eigen::Index>(free.size());
  Eigen::SparseMatrix<double> K(F, F);
  K.setFromTriplets(system.begin(), system.end());
  s.handle_coupling.resize(F, static_cast<Eigen::Index>(s.roles.handles.size()));
  s.handle_coupling.setFromTriplets(coupling.begin(), coupling.end());
  s.factor = detail::factorise_system(K, "ARAP system", CholeskySolves::parallel_columns);
}

ArapEditor::~ArapEditor() = default;
ArapEditor::ArapEditor(ArapEditor&&) noexcept = default;
ArapEditor& ArapEditor::operator=(ArapEditor&&) noexcept = default;

double ArapEditor::Impl::local_step(const Eigen::Matrix3Xd& x,
                                    std::vector<Eigen::Matrix3d>& rotations,
                                    std::vector<double>& cell_energy, int threads) const {
  const int cell_count = static_cast<int>(cells.size());
  cell_energy.resize(cells.size());
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1 && cell_count > 2000)
  for (int c = 0; c < cell_count; ++c) {
    const Eigen::Vector3d xi = x.col(cells[c]);
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    double deformed_norm = 0;  // sum w |d|^2
    for (int e = first[c]; e < first[c + 1]; ++e) {
      const Eigen::Vector3d d = xi - x.col(neighbour[e]);
      covariance.noalias() += (weight[e] * rest_edge[e]) * d.transpose();
      deformed_norm += weight[e] * d.squaredNorm();
    }
    const Eigen::Matrix3d R = closest_rotation(covariance, 0.5 * (rest_norm[c] + deformed_norm));
    rotations[c] = R;
    double energy = 0;
    for (int e = first[c]; e < first[c + 1]; ++e)
      energy += weight[e] * (xi - x.col(neighbour[e]) - R * rest_edge[e]).squaredNorm();
    cell_energy[c] = energy;
  }
  double energy = 0;
  for (double e : cell_energy) energy += e;
  return energy;
}

void ArapEditor::Impl::global_rhs(const std::vector<Eigen::Matrix3d>& rotations,
                                  const Eigen::MatrixXd& constant, Eigen::MatrixXd& rhs,
                                  int threads) const {
  const int free_count = static_cast<int>(free_cell.size());
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1 && free_count > 2000)
  for (int f = 0; f < free_count; ++f) {
    const int c = free_cell[f];
    Eigen::Vector3d b = rotations[c] * edge_sum[f];
    for (int e = first[c]; e < first[c + 1]; ++e)
      b.noalias() += rotations[neighbour_cell[e]] * (weight[e] * rest_edge[e]);
    rhs.row(f) = 0.5 * b.transpose() - constant.row(f);
  }
}

ArapResult ArapEditor::solve(const Eigen::MatrixX3d& handle_targets, const ArapOptions& options) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return solve(handle_targets, options, &impl_->own);
}

ArapResult ArapEditor::solve(const Eigen::MatrixX3d& handle_targets, const ArapOptions& options,
                             ArapWarmStart* warm) const {
  const Impl& s = *impl_;
  const detail::VertexRoles& roles = s.roles;
  detail::check_handle_targets(handle_targets, roles.handles.size());
  if (options.max_iterations < 1)
    throw ParameterError("ARAP needs at least 1 iteration, got " +
                         std::to_string(options.max_iterations));
  if (!(options.tolerance >= 0) || !std::isfinite(options.tolerance))
    throw ParameterError("the ARAP tolerance must be a finite number >= 0");
  if (options.threads < 0)
    throw ParameterError("the ARAP thread count must be >= 0, got " +
                         std::to_string(options.threads));
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  const bool warm_given = warm && !warm->empty();
  if (warm_given && (warm->rotations.size() != s.cells.size() ||
                     warm->free_positions.rows() != static_cast<Eigen::Index>(roles.free.size())))
    throw ParameterError("the ARAP warm start belongs to another editing session");
  std::vector<Eigen::Matrix3d> rotations =
      warm_given ? warm->rotations
                 : std::vector<Eigen::Matrix3d>(s.cells.size(), Eigen::Matrix3d::Identity());
  std::vector<double> cell_energy;

  ArapResult result;
  // x: the current positions, one column per vertex (the free ones placed from u below).
  Eigen::Matrix3Xd x = s.rest_columns;
  Eigen::MatrixX3d handle_displacement(handle_targets.rows(), 3);
  for (size_t i = 0; i < roles.handles.size(); ++i) {
    const Eigen::Index row = static_cast<Eigen::Index>(i);
    handle_displacement.row(row) =
        handle_targets.row(row) - s.rest_columns.col(roles.handles[i]).transpose();
    x.col(roles.handles[i]) = handle_targets.row(row).transpose();
  }
  const int free_count = static_cast<int>(roles.free.size());
  // The warm start's free positions only serve to measure the first iteration's move.
  auto finish = [&] {
    result.positions = x.transpose();
    if (!warm) return;
    warm->rotations = std::move(rotations);
    warm->free_positions.resize(free_count, 3);
    for (int f = 0; f < free_count; ++f) warm->free_positions.row(f) = x.col(roles.free[f]);
  };
  if (free_count == 0) {
    result.energies.push_back(s.local_step(x, rotations, cell_energy, threads));
    result.converged = true;
    finish();
    return result;
  }
  // u: the free vertices' displacements from rest, `rotations` their cells' rotations (the local
  // step's for u, except before the first iteration) and `energy` the energy of the two.
  Eigen::MatrixXd u = Eigen::MatrixXd::Zero(free_count, 3);
  if (warm_given)
    for (int f = 0; f < free_count; ++f)
      u.row(f) = warm->free_positions.row(f) - s.rest_columns.col(roles.free[f]).transpose();
  auto place = [&](const Eigen::MatrixXd& d) {
    for (int f = 0; f < free_count; ++f)
      x.col(roles.free[f]) = s.rest_columns.col(roles.free[f]) + d.row(f).transpose();
  };
  Eigen::MatrixXd constant = s.handle_coupling * handle_displacement;
  for (int f = 0; f < free_count; ++f) constant.row(f) += s.edge_sum[f].transpose();
  // The local-global map G (global step with the rotations of u) as a fixed-point iteration
  // u <- G(u), accelerated by Anderson's method (Peng et al. 2018): the next iterate combines the
  // last few G values so as to cancel the residuals f = G(u) - u seen so far. The local-global
  // step alone contracts slowly on large motions (a rigid 34 degree turn of all of spot left
  // 3.6e-2 of the diagonal after 10 steps). An accelerated iterate is kept only if its energy
  // (after its local step) is below the current one; otherwise the plain step G(u) is taken and
  // the history cleared, so the energy never increases either way. Either way one local step
  // gives both the energy of the new iterate and the rotations of the next global step.
  const int history = std::max(0, options.anderson_history);
  std::optional<AndersonHistory> anderson;
  if (history > 0) anderson.emplace(static_cast<Eigen::Index>(free_count) * 3, history, threads);
  Eigen::MatrixXd g(free_count, 3), f(free_count, 3), previous_f, previous_g, candidate;
  std::vector<Eigen::Matrix3d> candidate_rotations;
  double energy = std::numeric_limits<double>::infinity();
  while (result.iterations < options.max_iterations) {
    if (options.cancel && *options.cancel) throw Cancelled();
    s.global_rhs(rotations, constant, g, threads);
    s.factor->solve_in_place(g, threads);
    f.noalias() = g - u;
    ++result.iterations;
    // Converged when a local-global step would move no vertex more than the tolerance: the
    // fixed-point residual, which the acceleration keeps close to the distance from the solution.
    result.converged = f.rowwise().norm().maxCoeff() <= options.tolerance * s.scale;
    bool accelerated = false;
    if (anderson && previous_f.size() > 0 && !result.converged &&
        anderson->extrapolate(f, previous_f, g, previous_g, candidate)) {
      place(candidate);
      candidate_rotations.resize(rotations.size());
      const double candidate_energy = s.local_step(x, candidate_rotations, cell_energy, threads);
      if (candidate_energy < energy) {
        u.swap(candidate);
        rotations.swap(candidate_rotations);
        energy = candidate_energy;
        accelerated = true;
      } else {
        anderson->clear();
      }
    }
    if (!accelerated) {
      u = g;
      place(u);
      energy = s.local_step(x, rotations, cell_energy, threads);
    }
    previous_f.swap(f);
    previous_g.swap(g);
    if (f.size() == 0) f.resize(free_count, 3), g.resize(free_count, 3);
    result.energies.push_back(energy);
    if (result.converged) break;
  }
  finish();
  return result;
}

const std::vector<int>& ArapEditor::handles() const { return impl_->roles.handles; }

std::size_t ArapEditor::memory_bytes() const {
  using detail::bytes_of;
  const Impl& s = *impl_;
  std::size_t bytes =
      sizeof(Impl) + sizeof(double) * static_cast<std::size_t>(s.rest_columns.size());
  bytes += bytes_of(s.roles) + bytes_of(s.cells) + bytes_of(s.cell_index) + bytes_of(s.first) +
           bytes_of(s.neighbour) + bytes_of(s.neighbour_cell) + bytes_of(s.weight) +
           bytes_of(s.rest_edge) + bytes_of(s.rest_norm) + bytes_of(s.free_cell) +
           bytes_of(s.edge_sum) + bytes_of(s.handle_coupling) +
           (s.factor ? s.factor->memory_bytes() : 0);
  std::lock_guard lock(impl_->mutex);
  return bytes + bytes_of(s.own.rotations) +
         sizeof(double) * static_cast<std::size_t>(s.own.free_positions.size());
}

int ArapEditor::free_vertex_count() const { return static_cast<int>(impl_->roles.free.size()); }

}  // namespace lapmesh
