// lapmesh's supernodal solve kernel (sparse_cholesky.cpp, SupernodalSolver), included twice
// there: once as it is and once compiled for AVX2 and FMA, each with its own multiply-add (Op).
// Not a header of its own: the two copies must live in separate namespaces.
// A pass's W right-hand sides of one row as Pack<W>::n chunks of Pack<W>::step doubles (GCC's
// vector types: SSE2 pairs in the portable build, AVX registers in the FMA kernel).
template <int W, bool wide>
struct Pack {
  static constexpr int step = W == 1 ? 1 : wide && W >= 4 ? 4 : 2, n = W / step;
  using C = std::conditional_t<step == 1, double, std::conditional_t<step == 2, v2d, v4d>>;
};
template <class C>
inline C load(const double* p) {
  C c;
  std::memcpy(&c, p, sizeof c);
  return c;
}
template <class C>
inline void store(double* p, C c) {
  std::memcpy(p, &c, sizeof c);
}

// sum over the supernode's columns j ascending of L(r, j) y_j into below[r], for its `count`
// rows below (column j's at L + j * stride), then Y[rows[r]] -= below[r].
template <int W, class Op>
inline void forward_below(const double* L, int stride, int columns, const double* y, int count,
                          double* below, const int* rows, double* Y) {
  using P = Pack<W, Op::wide>;
  using C = typename P::C;
  std::fill_n(below, static_cast<std::int64_t>(count) * W, 0.0);
  int j = 0;
  for (; j + kColumnBlock <= columns; j += kColumnBlock) {
    const double* c0 = L + static_cast<std::int64_t>(j) * stride;
    const double* c1 = c0 + stride;
    const double* c2 = c1 + stride;
    const double* c3 = c2 + stride;
    C y0[P::n], y1[P::n], y2[P::n], y3[P::n];
    for (int h = 0; h < P::n; ++h) {
      y0[h] = load<C>(y + j * W + h * P::step);
      y1[h] = load<C>(y + (j + 1) * W + h * P::step);
      y2[h] = load<C>(y + (j + 2) * W + h * P::step);
      y3[h] = load<C>(y + (j + 3) * W + h * P::step);
    }
    for (int r = 0; r < count; ++r) {
      double* b = below + static_cast<std::int64_t>(r) * W;
      const double a0 = c0[r], a1 = c1[r], a2 = c2[r], a3 = c3[r];
      for (int h = 0; h < P::n; ++h) {
        C t = load<C>(b + h * P::step);
        t = Op::madd(t, a0, y0[h]);
        t = Op::madd(t, a1, y1[h]);
        t = Op::madd(t, a2, y2[h]);
        t = Op::madd(t, a3, y3[h]);
        store(b + h * P::step, t);
      }
    }
  }
  for (; j < columns; ++j) {
    const double* c = L + static_cast<std::int64_t>(j) * stride;
    C yj[P::n];
    for (int h = 0; h < P::n; ++h) yj[h] = load<C>(y + j * W + h * P::step);
    for (int r = 0; r < count; ++r) {
      double* b = below + static_cast<std::int64_t>(r) * W;
      for (int h = 0; h < P::n; ++h)
        store(b + h * P::step, Op::madd(load<C>(b + h * P::step), c[r], yj[h]));
    }
  }
  for (int r = 0; r < count; ++r) {
    const double* b = below + static_cast<std::int64_t>(r) * W;
    double* target = Y + static_cast<std::int64_t>(rows[r]) * W;
    for (int h = 0; h < P::n; ++h)
      store(target + h * P::step, load<C>(target + h * P::step) - load<C>(b + h * P::step));
  }
}

// sums[j .. j + K) = the sums over the rows below r ascending of L(r, j) x_r.
template <int K, int W, class Op>
inline void backward_columns(const double* L, int stride, int j, const double* below, int count,
                             double* sums) {
  using P = Pack<W, Op::wide>;
  using C = typename P::C;
  const double* c[K];
  for (int k = 0; k < K; ++k) c[k] = L + static_cast<std::int64_t>(j + k) * stride;
  C t[K][P::n];
  for (int k = 0; k < K; ++k)
    for (int h = 0; h < P::n; ++h) t[k][h] = C{};
  for (int r = 0; r < count; ++r) {
    const double* x = below + static_cast<std::int64_t>(r) * W;
    for (int h = 0; h < P::n; ++h) {
      const C xh = load<C>(x + h * P::step);
      for (int k = 0; k < K; ++k) t[k][h] = Op::madd(t[k][h], c[k][r], xh);
    }
  }
  for (int k = 0; k < K; ++k)
    for (int h = 0; h < P::n; ++h) store(sums + (j + k) * W + h * P::step, t[k][h]);
}

// sums[j] = sum over the rows below r ascending of L(r, j) x_r, for the supernode's columns j:
// 8 independent sums at a time (4 columns of two or more registers, or 8 of one), enough to
// hide the additions' latency. The grouping does not change any column's sum.
template <int W, class Op>
inline void backward_below(const double* L, int stride, int columns, const double* below, int count,
                           double* sums) {
  constexpr int K = Pack<W, Op::wide>::n >= 2 ? 4 : 8;
  int j = 0;
  for (; j + K <= columns; j += K) backward_columns<K, W, Op>(L, stride, j, below, count, sums);
  if constexpr (K == 8)
    if (j + 4 <= columns) {
      backward_columns<4, W, Op>(L, stride, j, below, count, sums);
      j += 4;
    }
  for (; j < columns; ++j) backward_columns<1, W, Op>(L, stride, j, below, count, sums);
}

// L y = b, supernode by supernode, in Y (n x W).
template <int W, class Op>
void forward_run(const SupernodalSolver& f, double* Y, double* below) {
  using P = Pack<W, Op::wide>;
  using C = typename P::C;
  const cholmod_factor& L = *f.factor;
  const auto* super = static_cast<const int*>(L.super);
  const auto* pi = static_cast<const int*>(L.pi);
  const auto* px = static_cast<const int*>(L.px);
  const auto* s_rows = static_cast<const int*>(L.s);
  const auto* x = static_cast<const double*>(L.x);
  const auto nsuper = static_cast<std::int64_t>(L.nsuper);
  for (std::int64_t s = 0; s < nsuper; ++s) {
    const int k1 = super[s], nscol = super[s + 1] - k1, nsrow = pi[s + 1] - pi[s];
    // The rows below are scattered over Y: fetched while the diagonal block is solved.
    for (int i = pi[s] + nscol; i < pi[s + 1]; ++i)
      __builtin_prefetch(Y + static_cast<std::int64_t>(s_rows[i]) * W, 1);
    const double* Ls = x + px[s];
    const double* inverse = f.inverse_diagonal.data() + k1;
    double* ys = Y + static_cast<std::int64_t>(k1) * W;
    // The diagonal block in blocks of kColumnBlock columns: each block's own triangle column by
    // column, then the rows under it in the block, each updated once for the block's columns (in
    // ascending column order, as column by column would).
    for (int b = 0; b < nscol; b += kColumnBlock) {
      const int e = std::min(b + kColumnBlock, nscol);
      for (int j = b; j < e; ++j) {
        const double* c = Ls + static_cast<std::int64_t>(j) * nsrow;
        C yj[P::n];
        for (int h = 0; h < P::n; ++h) {
          yj[h] = load<C>(ys + j * W + h * P::step) * inverse[j];
          store(ys + j * W + h * P::step, yj[h]);
        }
        for (int i = j + 1; i < e; ++i)
          for (int h = 0; h < P::n; ++h) {
            double* yi = ys + i * W + h * P::step;
            store(yi, Op::nmadd(load<C>(yi), c[i], yj[h]));
          }
      }
      if (e == nscol) break;
      const double* cb = Ls + static_cast<std::int64_t>(b) * nsrow;
      for (int i = e; i < nscol; ++i)
        for (int h = 0; h < P::n; ++h) {
          double* yi = ys + i * W + h * P::step;
          C t = load<C>(yi);
          for (int j = b; j < e; ++j)
            t = Op::nmadd(t, cb[static_cast<std::int64_t>(j - b) * nsrow + i],
                          load<C>(ys + j * W + h * P::step));
          store(yi, t);
        }
    }
    if (nsrow > nscol)
      forward_below<W, Op>(Ls + nscol, nsrow, nscol, ys, nsrow - nscol, below,
                           s_rows + pi[s] + nscol, Y);
  }
}

// L^T x = y, supernode by supernode from the last, in Y.
template <int W, class Op>
void backward_run(const SupernodalSolver& f, double* Y, double* below, double* sums) {
  using P = Pack<W, Op::wide>;
  using C = typename P::C;
  const cholmod_factor& L = *f.factor;
  const auto* super = static_cast<const int*>(L.super);
  const auto* pi = static_cast<const int*>(L.pi);
  const auto* px = static_cast<const int*>(L.px);
  const auto* s_rows = static_cast<const int*>(L.s);
  const auto* x = static_cast<const double*>(L.x);
  for (std::int64_t s = static_cast<std::int64_t>(L.nsuper); s-- > 0;) {
    const int k1 = super[s], nscol = super[s + 1] - k1, nsrow = pi[s + 1] - pi[s];
    const int rows_below = nsrow - nscol;
    const double* Ls = x + px[s];
    const double* inverse = f.inverse_diagonal.data() + k1;
    double* ys = Y + static_cast<std::int64_t>(k1) * W;
    const int* rows = s_rows + pi[s] + nscol;
    if (s > 0) {  // the next supernode's rows below, fetched while this one is solved
      const std::int64_t t = s - 1;
      for (int i = pi[t] + (super[t + 1] - super[t]); i < pi[t + 1]; ++i)
        __builtin_prefetch(Y + static_cast<std::int64_t>(s_rows[i]) * W);
    }
    for (int r = 0; r < rows_below; ++r) {
      const double* source = Y + static_cast<std::int64_t>(rows[r]) * W;
      double* b = below + static_cast<std::int64_t>(r) * W;
      for (int h = 0; h < P::n; ++h) store(b + h * P::step, load<C>(source + h * P::step));
    }
    backward_below<W, Op>(Ls + nscol, nsrow, nscol, below, rows_below, sums);
    // The diagonal block in blocks of kColumnBlock columns, the last first: each block's own
    // triangle row by row of its transpose, then the block's solved rows are added into the sums
    // of the columns before it (in ascending row order).
    for (int b = (nscol - 1) / kColumnBlock * kColumnBlock; b >= 0; b -= kColumnBlock) {
      const int e = std::min(b + kColumnBlock, nscol);
      for (int j = e; j-- > b;) {
        const double* c = Ls + static_cast<std::int64_t>(j) * nsrow;
        C acc[P::n];
        for (int h = 0; h < P::n; ++h)
          acc[h] = load<C>(ys + j * W + h * P::step) - load<C>(sums + j * W + h * P::step);
        for (int i = e; --i > j;)
          for (int h = 0; h < P::n; ++h)
            acc[h] = Op::nmadd(acc[h], c[i], load<C>(ys + i * W + h * P::step));
        for (int h = 0; h < P::n; ++h) store(ys + j * W + h * P::step, acc[h] * inverse[j]);
      }
      for (int j = 0; j < b; ++j) {
        const double* c = Ls + static_cast<std::int64_t>(j) * nsrow;
        for (int h = 0; h < P::n; ++h) {
          C t = load<C>(sums + j * W + h * P::step);
          for (int i = b; i < e; ++i) t = Op::madd(t, c[i], load<C>(ys + i * W + h * P::step));
          store(sums + j * W + h * P::step, t);
        }
      }
    }
  }
}
