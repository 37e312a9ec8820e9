#pragma once
// Spectral filters of mesh geometry through an eigenbasis (manifold-harmonics filtering, Vallet &
// Levy 2008): the coordinate functions are projected on the basis, scaled per frequency and
// reconstructed.
//
// These run on every slider move, so the work is shaped for it: compute the coefficients once
// per (basis, positions) with spectral_coefficients and keep them beside the basis; each filter
// after that is a single matrix product over only the columns of Phi it needs, never a copy of
// Phi.
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "lapmesh/spectrum.h"

namespace lapmesh {

// Spectral coefficients of the coordinate functions: c = Phi^T M X.
// Inputs: basis (n x k vectors, mass n), positions X (n x 3). Output: k x 3.
Eigen::MatrixX3d spectral_coefficients(const Eigenbasis& basis, const Eigen::MatrixX3d& positions);

// Low-pass: the geometry rebuilt from its first `keep` frequencies, X' = Phi_keep c_keep. The part
// of X outside the basis is dropped too (with keep = k = n this is the identity).
// Inputs: basis, coefficients = spectral_coefficients(basis, X), 1 <= keep <= k. Output: n x 3.
Eigen::MatrixX3d lowpass_filter(const Eigenbasis& basis, const Eigen::MatrixX3d& coefficients,
                                int keep);

// General transfer function: frequency i is scaled by gains[i]; frequencies past gains.size()
// keep gain 1, and so does everything outside a partial basis, since X' = X + Phi (g - 1) c keeps
// the residual X - Phi c. Gains above 1 exaggerate features, 0 removes a frequency. Only the
// columns of Phi whose gain differs from 1 are read.
// Inputs: basis, positions X (n x 3), coefficients = spectral_coefficients(basis, X), gains
// (at most k, finite). Output: n x 3.
Eigen::MatrixX3d transfer_filter(const Eigenbasis& basis, const Eigen::MatrixX3d& positions,
                                 const Eigen::MatrixX3d& coefficients,
                                 const Eigen::VectorXd& gains);

// Gains of a band-reject filter for transfer_filter: 0 at each listed frequency (0-based,
// < basis_size; repeats allowed), 1 elsewhere. Output: basis_size gains.
Eigen::VectorXd bandreject_gains(int basis_size, const std::vector<int>& frequencies);

// Gains g_i = e^(-t lambda_i) of the heat kernel after time t >= 0, for transfer_filter.
// Inputs: eigenvalues (k). Output: k gains.
Eigen::VectorXd heat_gains(const Eigen::VectorXd& eigenvalues, double t);

// Gains g_i = gain(lambda_i) of any transfer function of the eigenvalue; every value must be
// finite. Inputs: eigenvalues (k). Output: k gains.
Eigen::VectorXd gains_of_eigenvalues(const Eigen::VectorXd& eigenvalues,
                                     const std::function<double(double)>& gain);

}  // namespace lapmesh
