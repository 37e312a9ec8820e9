#include "spectrum/blas.h"

#include <immintrin.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <stdexcept>
#include <utility>
#include <vector>

#include <omp.h>

extern "C" void dgemm_(const char* transa, const char* transb, const int* m, const int* n,
                       const int* k, const double* alpha, const double* a, const int* lda,
                       const double* b, const int* ldb, const double* beta, double* c,
                       const int* ldc);

namespace lapmesh {
namespace {

// The long side is cut into parts of at least this many rows (one call below twice as many:
// cheaper than a parallel region; well above it the split pays, as it already does on an
// 11k-vertex mesh's eigenbasis: docs/performance.md).
constexpr Eigen::Index kSplitRows = 2048;
// At most this many parts. The parts, and so every sum, depend on the shapes alone, never on the
// thread count (docs/eigenbasis.md, "Determinism"): threads take whole parts. A power of two, so
// 1, 2, 4, 8 or 16 threads share them evenly; more threads than parts wait.
constexpr Eigen::Index kMaxParts = 16;
// multiply_in_place's rows per block: the block's product (rows x C.cols()) stays in cache.
constexpr Eigen::Index kInPlaceRows = 512;

// lapmesh's own kernels for the narrow products (docs/eigenbasis.md, "The orthogonalisation's
// own kernels"): A^T B and A B with A tall (n x m, any m) and B or C narrow (at most
// kNarrowColumns columns). A general GEMM packs both operands and runs its edge kernels on
// shapes like these; here A is read once, straight from where it lies, and only B (small) is
// packed. Built for AVX2 and FMA whatever the build's -march; used only where the CPU has both.
#define LAPMESH_AVX2 __attribute__((target("avx2,fma")))
// The kernels' loops over registers carry "#pragma GCC unroll": unrolled early, GCC keeps the
// accumulators in registers; unrolled late, it stores every one of them to the stack on every
// step.

// Rows of A^T B's kernel per block: the block of B it reads (at most 16 x 1024 doubles) stays in
// L2 while every column group of A passes over it, and A's columns are read in long runs; the
// lane sums (4 m w doubles) are updated once a block.
constexpr Eigen::Index kTnBlockRows = 1024;

LAPMESH_AVX2 inline __m256i tail_mask(Eigen::Index left) {  // the first `left` (1..3) lanes
  return _mm256_set_epi64x(0, left > 2 ? -1 : 0, left > 1 ? -1 : 0, -1);
}

// acc[(i * w + j) * 4 + lane] += sum over the block's rows r == lane (mod 4) of
// A(r, i) B(r, j), for I columns of A and J of B (w = acc's row length).
template <int I, int J>
LAPMESH_AVX2 void tn_tile(Eigen::Index rows, const double* a, Eigen::Index lda, const double* b,
                          Eigen::Index ldb, double* acc, Eigen::Index w) {
  __m256d s[I][J];
#pragma GCC unroll 16
  for (int i = 0; i < I; ++i)
#pragma GCC unroll 16
    for (int j = 0; j < J; ++j) s[i][j] = _mm256_setzero_pd();
  Eigen::Index r = 0;
  for (; r + 4 <= rows; r += 4) {
    __m256d av[I];
#pragma GCC unroll 16
    for (int i = 0; i < I; ++i) av[i] = _mm256_loadu_pd(a + i * lda + r);
#pragma GCC unroll 16
    for (int j = 0; j < J; ++j) {
      const __m256d bv = _mm256_loadu_pd(b + j * ldb + r);
#pragma GCC unroll 16
      for (int i = 0; i < I; ++i) s[i][j] = _mm256_fmadd_pd(av[i], bv, s[i][j]);
    }
  }
  if (r < rows) {
    const __m256i mask = tail_mask(rows - r);
    __m256d av[I];
#pragma GCC unroll 16
    for (int i = 0; i < I; ++i) av[i] = _mm256_maskload_pd(a + i * lda + r, mask);
#pragma GCC unroll 16
    for (int j = 0; j < J; ++j) {
      const __m256d bv = _mm256_maskload_pd(b + j * ldb + r, mask);
#pragma GCC unroll 16
      for (int i = 0; i < I; ++i) s[i][j] = _mm256_fmadd_pd(av[i], bv, s[i][j]);
    }
  }
#pragma GCC unroll 16
  for (int i = 0; i < I; ++i)
#pragma GCC unroll 16
    for (int j = 0; j < J; ++j) {
      double* target = acc + (i * w + j) * 4;
      _mm256_storeu_pd(target, _mm256_add_pd(_mm256_loadu_pd(target), s[i][j]));
    }
}

using TnTile = void (*)(Eigen::Index, const double*, Eigen::Index, const double*, Eigen::Index,
                        double*, Eigen::Index);
constexpr TnTile kTnTiles[3][4] = {
    {tn_tile<1, 1>, tn_tile<1, 2>, tn_tile<1, 3>, tn_tile<1, 4>},
    {tn_tile<2, 1>, tn_tile<2, 2>, tn_tile<2, 3>, tn_tile<2, 4>},
    {tn_tile<3, 1>, tn_tile<3, 2>, tn_tile<3, 3>, tn_tile<3, 4>},
};

// S (m x w, leading dimension m) = A^T B over `rows` rows; acc: 4 m w doubles of scratch. The
// order of every sum is fixed by rows, m and w alone.
LAPMESH_AVX2 void tn_part(Eigen::Index rows, Eigen::Index m, Eigen::Index w, const double* a,
                          Eigen::Index lda, const double* b, Eigen::Index ldb, double* acc,
                          double* S) {
  std::fill(acc, acc + 4 * m * w, 0.0);
  for (Eigen::Index begin = 0; begin < rows; begin += kTnBlockRows) {
    const Eigen::Index length = std::min(kTnBlockRows, rows - begin);
    for (Eigen::Index i = 0; i < m; i += 3) {
      const Eigen::Index I = std::min<Eigen::Index>(3, m - i);
      for (Eigen::Index j = 0; j < w; j += 4) {
        const Eigen::Index J = std::min<Eigen::Index>(4, w - j);
        kTnTiles[I - 1][J - 1](length, a + i * lda + begin, lda, b + j * ldb + begin, ldb,
                               acc + (i * w + j) * 4, w);
      }
    }
  }
  for (Eigen::Index i = 0; i < m; ++i)
    for (Eigen::Index j = 0; j < w; ++j) {
      const double* lanes = acc + (i * w + j) * 4;
      S[i + j * m] = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
    }
}

// Rows of nn_part_columns' register tile: three vectors of four, against four columns of B.
constexpr Eigen::Index kNnTileRows = 12;
// Up to this inner length A B runs in nn_part_columns: the result's block, packed by rows
// (nn_part), costs more than A's few column streams read in place; beyond it those streams
// are too many for the hardware prefetcher and the TLB.
constexpr Eigen::Index kNnColumnsInner = 16;

// C(rows, J columns) = alpha A(rows, :) B(:, J columns) + beta C over a tile of at most 12 rows
// (V vectors, the last one masked when Masked). bp: B packed by rows (w doubles a row, offset
// to the tile's first column). Prefetch: A's next tile of rows, column by column (A's columns
// are too many streams for the hardware prefetcher to follow).
template <int V, int J, bool Masked, bool Prefetch>
LAPMESH_AVX2 void nn_column_tile(const double* a, Eigen::Index lda, Eigen::Index inner,
                                 const double* bp, Eigen::Index w, double alpha, double beta,
                                 double* c, Eigen::Index ldc, __m256i mask) {
  __m256d s[V][J];
#pragma GCC unroll 16
  for (int v = 0; v < V; ++v)
#pragma GCC unroll 16
    for (int j = 0; j < J; ++j) s[v][j] = _mm256_setzero_pd();
  for (Eigen::Index k = 0; k < inner; ++k) {
    const double* column = a + k * lda;
    if (Prefetch) {
      _mm_prefetch(reinterpret_cast<const char*>(column + kNnTileRows), _MM_HINT_T0);
      _mm_prefetch(reinterpret_cast<const char*>(column + 2 * kNnTileRows - 1), _MM_HINT_T0);
    }
    __m256d av[V];
#pragma GCC unroll 16
    for (int v = 0; v < V; ++v)
      av[v] = Masked && v == V - 1 ? _mm256_maskload_pd(column + 4 * v, mask)
                                   : _mm256_loadu_pd(column + 4 * v);
#pragma GCC unroll 16
    for (int j = 0; j < J; ++j) {
      const __m256d bv = _mm256_broadcast_sd(bp + k * w + j);
#pragma GCC unroll 16
      for (int v = 0; v < V; ++v) s[v][j] = _mm256_fmadd_pd(av[v], bv, s[v][j]);
    }
  }
  const __m256d alphas = _mm256_set1_pd(alpha), betas = _mm256_set1_pd(beta);
#pragma GCC unroll 16
  for (int j = 0; j < J; ++j)
#pragma GCC unroll 16
    for (int v = 0; v < V; ++v) {
      double* target = c + j * ldc + 4 * v;
      const bool partial = Masked && v == V - 1;
      __m256d result = _mm256_mul_pd(alphas, s[v][j]);
      if (beta != 0.0) {
        const __m256d old = partial ? _mm256_maskload_pd(target, mask) : _mm256_loadu_pd(target);
        result = beta == 1.0 ? _mm256_fmadd_pd(alphas, s[v][j], old)
                             : _mm256_fmadd_pd(alphas, s[v][j], _mm256_mul_pd(betas, old));
      }
      if (partial)
        _mm256_maskstore_pd(target, mask, result);
      else
        _mm256_storeu_pd(target, result);
    }
}

using NnColumnTile = void (*)(const double*, Eigen::Index, Eigen::Index, const double*,
                              Eigen::Index, double, double, double*, Eigen::Index, __m256i);
// [prefetch][J - 1]: full tiles of 12 rows.
constexpr NnColumnTile kNnColumnFull[2][4] = {
    {nn_column_tile<3, 1, false, false>, nn_column_tile<3, 2, false, false>,
     nn_column_tile<3, 3, false, false>, nn_column_tile<3, 4, false, false>},
    {nn_column_tile<3, 1, false, true>, nn_column_tile<3, 2, false, true>,
     nn_column_tile<3, 3, false, true>, nn_column_tile<3, 4, false, true>},
};
// [V - 1][J - 1]: the last, short tile (1 to 11 rows).
constexpr NnColumnTile kNnColumnShort[3][4] = {
    {nn_column_tile<1, 1, true, false>, nn_column_tile<1, 2, true, false>,
     nn_column_tile<1, 3, true, false>, nn_column_tile<1, 4, true, false>},
    {nn_column_tile<2, 1, true, false>, nn_column_tile<2, 2, true, false>,
     nn_column_tile<2, 3, true, false>, nn_column_tile<2, 4, true, false>},
    {nn_column_tile<3, 1, true, false>, nn_column_tile<3, 2, true, false>,
     nn_column_tile<3, 3, true, false>, nn_column_tile<3, 4, true, false>},
};

// nn_part for a short inner dimension: C's tiles in registers, A's few columns read in place.
LAPMESH_AVX2 void nn_part_columns(Eigen::Index rows, Eigen::Index inner, Eigen::Index w,
                                  const double* a, Eigen::Index lda, const double* bp,
                                  Eigen::Index width, double beta, double* c, Eigen::Index ldc) {
  const double alpha = 1.0;
  const __m256i all = _mm256_set1_epi64x(-1);
  Eigen::Index r = 0;
  for (; r + kNnTileRows <= rows; r += kNnTileRows)
    for (Eigen::Index j = 0; j < w; j += 4) {
      const Eigen::Index J = std::min<Eigen::Index>(4, w - j);
      kNnColumnFull[j == 0 ? 1 : 0][J - 1](a + r, lda, inner, bp + j, width, alpha, beta,
                                           c + r + j * ldc, ldc, all);
    }
  if (r < rows) {
    const Eigen::Index left = rows - r, V = (left + 3) / 4;
    const __m256i mask = left % 4 == 0 ? all : tail_mask(left % 4);
    for (Eigen::Index j = 0; j < w; j += 4) {
      const Eigen::Index J = std::min<Eigen::Index>(4, w - j);
      kNnColumnShort[V - 1][J - 1](a + r, lda, inner, bp + j, width, alpha, beta, c + r + j * ldc,
                                   ldc, mask);
    }
  }
}

// A B's rows per block: the block of the result, packed by rows, holds at most this many doubles
// (16 KiB), so it stays in L1 while every column group of A passes over it.
constexpr Eigen::Index kNnBlockDoubles = 2048;

// block (rows x 4 V, packed by rows) += A(rows, I columns) bp(I rows), bp packed by rows of 4 V
// doubles. I x V vectors of B stay in registers; A's I columns are read as I sequential
// streams. For V = 1 each row's sum runs in two chains (even and odd columns), which hides
// the FMA's latency where the chain would be long.
template <int I, int V>
LAPMESH_AVX2 void nn_tile(Eigen::Index rows, const double* a, Eigen::Index lda, const double* bp,
                          double* block) {
  __m256d b[I][V];
#pragma GCC unroll 16
  for (int i = 0; i < I; ++i)
#pragma GCC unroll 16
    for (int v = 0; v < V; ++v) b[i][v] = _mm256_loadu_pd(bp + (i * V + v) * 4);
  for (Eigen::Index r = 0; r < rows; ++r) {
    double* row = block + r * 4 * V;
    __m256d s[V], t[V];
#pragma GCC unroll 16
    for (int v = 0; v < V; ++v) {
      s[v] = _mm256_loadu_pd(row + 4 * v);
      t[v] = _mm256_setzero_pd();
    }
#pragma GCC unroll 16
    for (int i = 0; i < I; ++i) {
      const __m256d x = _mm256_broadcast_sd(a + i * lda + r);
#pragma GCC unroll 16
      for (int v = 0; v < V; ++v) {
        if (i % 2 == 0 || V > 1)
          s[v] = _mm256_fmadd_pd(x, b[i][v], s[v]);
        else
          t[v] = _mm256_fmadd_pd(x, b[i][v], t[v]);
      }
    }
#pragma GCC unroll 16
    for (int v = 0; v < V; ++v)
      _mm256_storeu_pd(row + 4 * v, V == 1 ? _mm256_add_pd(s[v], t[v]) : s[v]);
  }
}

using NnTile = void (*)(Eigen::Index, const double*, Eigen::Index, const double*, double*);
// A's columns a tile takes at most: up to 12 vectors of B in registers, with the row's
// chains and A's broadcast within the 16 registers.
constexpr Eigen::Index kNnColumns[4] = {12, 6, 4, 2};
template <int V, int... I>
constexpr std::array<NnTile, 12> nn_tiles(std::integer_sequence<int, I...>) {
  return {{nn_tile<I + 1, V>...}};
}
// [V - 1][I - 1], I <= kNnColumns[V - 1].
constexpr std::array<NnTile, 12> kNnTiles[4] = {
    nn_tiles<1>(std::make_integer_sequence<int, 12>()),
    nn_tiles<2>(std::make_integer_sequence<int, 6>()),
    nn_tiles<3>(std::make_integer_sequence<int, 4>()),
    nn_tiles<4>(std::make_integer_sequence<int, 2>()),
};

// C (rows x w) = A B + beta C over `rows` rows of A and C; bp: alpha B (inner x w) packed by
// rows of 4 V doubles (V = w / 4 rounded up, zeros past w); block: kNnBlockDoubles of scratch.
LAPMESH_AVX2 void nn_part(Eigen::Index rows, Eigen::Index inner, Eigen::Index w, const double* a,
                          Eigen::Index lda, const double* bp, double beta, double* c,
                          Eigen::Index ldc, double* block) {
  const Eigen::Index V = (w + 3) / 4, width = 4 * V, block_rows = kNnBlockDoubles / width;
  if (inner <= kNnColumnsInner) {
    nn_part_columns(rows, inner, w, a, lda, bp, width, beta, c, ldc);
    return;
  }
  const Eigen::Index group = kNnColumns[V - 1];
  for (Eigen::Index begin = 0; begin < rows; begin += block_rows) {
    const Eigen::Index length = std::min(block_rows, rows - begin);
    for (Eigen::Index r = 0; r < length; ++r)
      for (Eigen::Index j = 0; j < width; ++j)
        block[r * width + j] = j < w && beta != 0.0 ? beta * c[begin + r + j * ldc] : 0.0;
    for (Eigen::Index i = 0; i < inner; i += group)
      kNnTiles[V - 1][std::min(group, inner - i) - 1](length, a + i * lda + begin, lda,
                                                      bp + i * width, block);
    for (Eigen::Index j = 0; j < w; ++j)
      for (Eigen::Index r = 0; r < length; ++r) c[begin + r + j * ldc] = block[r * width + j];
  }
}

// bp for nn_part: alpha B packed by rows of 4 V doubles.
std::vector<double> pack_rows(const Eigen::Ref<const Eigen::MatrixXd>& B, double alpha) {
  const Eigen::Index width = 4 * ((B.cols() + 3) / 4);
  std::vector<double> packed(static_cast<std::size_t>(B.rows() * width), 0.0);
  for (Eigen::Index k = 0; k < B.rows(); ++k)
    for (Eigen::Index j = 0; j < B.cols(); ++j)
      packed[static_cast<std::size_t>(k * width + j)] = alpha * B(k, j);
  return packed;
}

std::atomic<NarrowKernels> requested_kernels{NarrowKernels::own};

bool cpu_has_avx2_fma() {
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
}

void call_gemm(bool transpose_a, int m, int n, int k, double alpha, const double* a, int lda,
               const double* b, int ldb, double beta, double* c, int ldc) {
  dgemm_(transpose_a ? "T" : "N", "N", &m, &n, &k, &alpha, a, &lda, b, &ldb, &beta, c, &ldc);
}

// How many parts a product whose long side has `rows` rows is cut into: the largest power of two
// with at least kSplitRows rows a part, at most kMaxParts.
Eigen::Index part_count(Eigen::Index rows) {
  Eigen::Index parts = 1;
  while (parts < kMaxParts && rows / (2 * parts) >= kSplitRows) parts *= 2;
  return parts;
}

int threads_for(Eigen::Index parts) {
  return static_cast<int>(std::min<Eigen::Index>(parts, std::max(1, omp_get_max_threads())));
}

// Scratch a thread reuses from call to call: A^T B's lane sums and the packed B.
std::vector<double>& thread_scratch(std::size_t size) {
  thread_local std::vector<double> scratch;
  if (scratch.size() < size) scratch.resize(size);
  return scratch;
}

// gemm through the kernels above: the same parts as through the BLAS.
void own_gemm(bool transpose_a, const Eigen::Ref<const Eigen::MatrixXd>& A,
              const Eigen::Ref<const Eigen::MatrixXd>& B, double alpha, double beta,
              Eigen::Ref<Eigen::MatrixXd> C, Eigen::Index parts) {
  const Eigen::Index m = C.rows(), w = C.cols(), inner = B.rows();
  const Eigen::Index lda = A.outerStride(), ldb = B.outerStride(), ldc = C.outerStride();
  if (!transpose_a) {
    const std::vector<double> packed = pack_rows(B, alpha);
#pragma omp parallel for schedule(static) num_threads(threads_for(parts))
    for (Eigen::Index part = 0; part < parts; ++part) {
      const Eigen::Index begin = m * part / parts, end = m * (part + 1) / parts;
      nn_part(end - begin, inner, w, A.data() + begin, lda, packed.data(), beta, C.data() + begin,
              ldc, thread_scratch(kNnBlockDoubles).data());
    }
    return;
  }
  // A^T B: every part's sum apart, then added in part order.
  std::vector<double> sums(static_cast<std::size_t>(parts * m * w));
#pragma omp parallel for schedule(static) num_threads(threads_for(parts))
  for (Eigen::Index part = 0; part < parts; ++part) {
    const Eigen::Index begin = inner * part / parts, end = inner * (part + 1) / parts;
    std::vector<double>& acc = thread_scratch(static_cast<std::size_t>(4 * m * w));
    tn_part(end - begin, m, w, A.data() + begin, lda, B.data() + begin, ldb, acc.data(),
            sums.data() + part * m * w);
  }
  for (Eigen::Index j = 0; j < w; ++j)
    for (Eigen::Index i = 0; i < m; ++i) {
      double sum = sums[static_cast<std::size_t>(i + j * m)];
      for (Eigen::Index part = 1; part < parts; ++part)
        sum += sums[static_cast<std::size_t>(part * m * w + i + j * m)];
      C(i, j) = beta == 0.0 ? alpha * sum : alpha * sum + beta * C(i, j);
    }
}

}  // namespace

void set_narrow_kernels(NarrowKernels kernels) { requested_kernels.store(kernels); }

bool own_narrow_kernels_active() {
  return requested_kernels.load() == NarrowKernels::own && cpu_has_avx2_fma();
}

void gemm(bool transpose_a, const Eigen::Ref<const Eigen::MatrixXd>& A,
          const Eigen::Ref<const Eigen::MatrixXd>& B, double alpha, double beta,
          Eigen::Ref<Eigen::MatrixXd> C) {
  const int m = static_cast<int>(C.rows()), n = static_cast<int>(C.cols());
  const Eigen::Index inner = B.rows();
  if (m == 0 || n == 0) return;
  if (inner == 0) {
    C *= beta;
    return;
  }
  const int lda = static_cast<int>(A.outerStride()), ldb = static_cast<int>(B.outerStride());
  const int ldc = static_cast<int>(C.outerStride());
  const Eigen::Index long_side = transpose_a ? inner : m;  // the dimension cut into parts
  const Eigen::Index parts = part_count(long_side);
  // A B with more than 4 columns of B over 9 to 16 inner columns (a block against the last two)
  // is the one narrow shape measured where OpenBLAS is faster than either own kernel.
  const bool blas_shape = !transpose_a && n > 4 && inner > 8 && inner <= 16;
  if (n <= kNarrowColumns && !blas_shape && own_narrow_kernels_active()) {
    own_gemm(transpose_a, A, B, alpha, beta, C, parts);
    return;
  }
  if (parts == 1) {
    call_gemm(transpose_a, m, n, static_cast<int>(inner), alpha, A.data(), lda, B.data(), ldb, beta,
              C.data(), ldc);
    return;
  }
  if (!transpose_a) {
    // Row blocks of A and C are independent products.
#pragma omp parallel for schedule(static) num_threads(threads_for(parts))
    for (Eigen::Index part = 0; part < parts; ++part) {
      const int begin = static_cast<int>(m * part / parts);
      const int end = static_cast<int>(m * (part + 1) / parts);
      call_gemm(false, end - begin, n, static_cast<int>(inner), alpha, A.data() + begin, lda,
                B.data(), ldb, beta, C.data() + begin, ldc);
    }
    return;
  }
  // A^T B: each part is a block of the inner dimension; the first goes into C, the others' sums
  // are added to it in part order.
  std::vector<Eigen::MatrixXd> partial(static_cast<size_t>(parts - 1));
#pragma omp parallel for schedule(static) num_threads(threads_for(parts))
  for (Eigen::Index part = 0; part < parts; ++part) {
    const Eigen::Index begin = inner * part / parts, end = inner * (part + 1) / parts;
    const int length = static_cast<int>(end - begin);
    if (part == 0) {
      call_gemm(true, m, n, length, alpha, A.data(), lda, B.data(), ldb, beta, C.data(), ldc);
    } else {
      Eigen::MatrixXd& sum = partial[static_cast<size_t>(part - 1)];
      sum.resize(m, n);
      call_gemm(true, m, n, length, alpha, A.col(0).data() + begin, lda, B.data() + begin, ldb, 0.0,
                sum.data(), m);
    }
  }
  for (const Eigen::MatrixXd& sum : partial) C += sum;
}

Eigen::MatrixXd product_tn(const Eigen::Ref<const Eigen::MatrixXd>& A,
                           const Eigen::Ref<const Eigen::MatrixXd>& B) {
  Eigen::MatrixXd C(A.cols(), B.cols());
  gemm(true, A, B, 1.0, 0.0, C);
  return C;
}

Eigen::MatrixXd product_nn(const Eigen::Ref<const Eigen::MatrixXd>& A,
                           const Eigen::Ref<const Eigen::MatrixXd>& B) {
  Eigen::MatrixXd C(A.rows(), B.cols());
  gemm(false, A, B, 1.0, 0.0, C);
  return C;
}

void multiply_in_place(Eigen::Ref<Eigen::MatrixXd> X, const Eigen::Ref<const Eigen::MatrixXd>& C) {
  const Eigen::Index n = X.rows(), inner = C.rows(), columns = C.cols();
  if (columns == 0 || n == 0) return;
  if (columns > X.cols() || inner > X.cols())
    throw std::invalid_argument("multiply_in_place: C does not fit X");
  if (inner == 0) {
    X.leftCols(columns).setZero();
    return;
  }
  const Eigen::Index blocks = (n + kInPlaceRows - 1) / kInPlaceRows;
  const int ldx = static_cast<int>(X.outerStride()), ldc = static_cast<int>(C.outerStride());
  // C packed by rows for the own kernel, which takes the narrow ones; empty: through the BLAS.
  std::vector<double> packed;
  if (columns <= kNarrowColumns && own_narrow_kernels_active()) packed = pack_rows(C, 1.0);
#pragma omp parallel num_threads(threads_for(blocks))
  {
    Eigen::MatrixXd product(kInPlaceRows, columns);
#pragma omp for schedule(static)
    for (Eigen::Index block = 0; block < blocks; ++block) {
      const Eigen::Index begin = block * kInPlaceRows, rows = std::min(kInPlaceRows, n - begin);
      if (packed.empty())
        call_gemm(false, static_cast<int>(rows), static_cast<int>(columns), static_cast<int>(inner),
                  1.0, X.data() + begin, ldx, C.data(), ldc, 0.0, product.data(),
                  static_cast<int>(kInPlaceRows));
      else
        nn_part(rows, inner, columns, X.data() + begin, ldx, packed.data(), 0.0, product.data(),
                kInPlaceRows, thread_scratch(kNnBlockDoubles).data());
      X.block(begin, 0, rows, columns) = product.topRows(rows);
    }
  }
}

}  // namespace lapmesh
