// Builds against the installed lapmesh::core only (no lapmesh source tree on the include path)
// and checks a known truth: the cotangent Laplacian's spectrum on the unit sphere approaches
// l(l+1) with multiplicity 2l+1. It deliberately skips tune_process(): results must not need it.
#include <cmath>
#include <cstdio>

#include <lapmesh/error.h>
#include <lapmesh/primitives.h>
#include <lapmesh/spectrum.h>

int main() {
  try {
    const lapmesh::Mesh sphere = lapmesh::icosphere(4);
    lapmesh::SpectrumOptions options;
    options.k = 9;
    const lapmesh::Eigenbasis basis = lapmesh::compute_eigenbasis(
        sphere, lapmesh::LaplacianKind::cotan, lapmesh::MassKind::voronoi, options);
    const double expected[9] = {0, 2, 2, 2, 6, 6, 6, 6, 6};
    int failures = 0;
    for (int i = 0; i < 9; ++i) {
      const double got = basis.eigenvalues[i];
      const bool ok =
          i == 0 ? std::abs(got) < 1e-8 : std::abs(got - expected[i]) < 0.02 * expected[i];
      std::printf("lambda_%d = %.6f (sphere: %g)%s\n", i, got, expected[i], ok ? "" : "  FAIL");
      failures += ok ? 0 : 1;
    }
    return failures == 0 ? 0 : 1;
  } catch (const lapmesh::Error& e) {
    std::fprintf(stderr, "lapmesh error: %s\n", e.what());
    return 1;
  }
}
