#pragma once
// Classical Laplacian smoothing, the filters users know from MeshLab and Open3D, to show beside
// the spectral ones. Every variant is a linear filter with the operator built once from the input
// geometry (as in Taubin 1995's analysis), so an iteration costs one sparse product or one pair of
// triangular solves.
#include <atomic>
#include <string_view>

#include <Eigen/Core>

#include "lapmesh/mass.h"
#include "lapmesh/mesh.h"

namespace lapmesh {

// Edge weights of the smoothing operator: uniform (every neighbour counts the same, the graph
// Laplacian), cotan (the cotangent Laplacian, which moves vertices along the surface normal
// rather than along the mesh's sampling) or robust (robust_laplacian.h: no negative weights on
// obtuse, degenerate or non-manifold triangles; its mass is its intrinsic barycentric one).
enum class SmoothingWeights { uniform, cotan, robust };

// "uniform", "cotan" or "robust"; anything else throws ParameterError.
SmoothingWeights parse_smoothing_weights(std::string_view name);
const char* to_string(SmoothingWeights weights);

// Explicit Laplacian smoothing: each iteration moves every vertex a fraction lambda of the way to
// the weighted mean of its neighbours, x <- x - lambda D^-1 L x (D the diagonal of L). Shrinks the
// shape as it smooths. A vertex whose faces are all degenerate has no neighbours' weight and
// stays put.
// Inputs: mesh, 0 < lambda <= 1, 1 <= iterations <= 10000; `cancel`, when given, is checked
// every iteration and throws Cancelled once set (as for every smoothing below).
// Output: n x 3 positions.
Eigen::MatrixX3d explicit_smoothing(const Mesh& mesh, SmoothingWeights weights, double lambda,
                                    int iterations, const std::atomic<bool>* cancel = nullptr);

// Taubin lambda|mu smoothing: each iteration is an explicit step with lambda > 0 then one with
// mu < -lambda, which inflates back what the first step shrank (a low-pass filter without the
// shrinkage). Open3D's defaults are lambda = 0.5, mu = -0.53.
// Inputs: mesh, 0 < lambda <= 1, -1 <= mu < -lambda, 1 <= iterations <= 10000. Output: n x 3.
Eigen::MatrixX3d taubin_smoothing(const Mesh& mesh, SmoothingWeights weights, double lambda,
                                  double mu, int iterations,
                                  const std::atomic<bool>* cancel = nullptr);

// Implicit smoothing (Desbrun et al. 1999, backward Euler on the heat equation): each iteration
// solves (M + t L) x' = M x, with M the identity for uniform weights and the lumped mass (`mass`;
// robust weights have their own, operators.h) otherwise, so t is dimensionless for uniform
// weights and an area for the others.
// M + t L is factorised once (sparse Cholesky) and every iteration reuses the factor. Unlike
// explicit smoothing it is stable for any t.
// Inputs: mesh, t >= 0 (finite), 1 <= iterations <= 10000. Output: n x 3 positions.
Eigen::MatrixX3d implicit_smoothing(const Mesh& mesh, SmoothingWeights weights, double t,
                                    int iterations, MassKind mass = MassKind::voronoi,
                                    const std::atomic<bool>* cancel = nullptr);

// The time step implicit smoothing uses when none is given (the CLI and the HTTP API alike): 1 for
// uniform weights; 0.001 x the surface area for cotan and robust weights, where t is an area, so
// the default smooths a mesh the same at any scale.
double default_implicit_time_step(const Mesh& mesh, SmoothingWeights weights);

}  // namespace lapmesh
