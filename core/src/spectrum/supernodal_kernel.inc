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
    double* target = Y + static_cast<std::int64_t>(rows[r]) * W;
    const double* b = below + static_cast<std::int64_t>(r) * W;
    for (int h = 0; h < P::n; ++h)
      store(target + h * P::step, load<C>(target + h * P::step) - load<C>(b + h * P::step));
  }
}

// sums[j] = sum over the rows below r ascending of L(r, j) x_r, for the supernode's columns j.
template <int W, class Op>
inline void backward_below(const double* L, int stride, int columns, const double* below, int count,
                           double* sums) {
  using P = Pack<W, Op::wide>;
  using C = typename P::C;
  int j = 0;
  for (; j + kColumnBlock <= columns; j += kColumnBlock) {
    const double* c0 = L + static_cast<std::int64_t>(j) * stride;
    const double* c1 = c0 + stride;
    const double* c2 = c1 + stride;
    const double* c3 = c2 + stride;
    C t0[P::n], t1[P::n], t2[P::n], t3[P::n];
    for (int h = 0; h < P::n; ++h) t0[h] = t1[h] = t2[h] = t3[h] = C{};
    for (int r = 0; r < count; ++r) {
      const double* x = below + static_cast<std::int64_t>(r) * W;
      const double a0 = c0[r], a1 = c1[r], a2 = c2[r], a3 = c3[r];
      for (int h = 0; h < P::n; ++h) {
        const C xh = load<C>(x + h * P::step);
        t0[h] = Op::madd(t0[h], a0, xh);
        t1[h] = Op::madd(t1[h], a1, xh);
        t2[h] = Op::madd(t2[h], a2, xh);
        t3[h] = Op::madd(t3[h], a3, xh);
      }
    }
    for (int h = 0; h < P::n; ++h) {
      store(sums + j * W + h * P::step, t0[h]);
      store(sums + (j + 1) * W + h * P::step, t1[h]);
      store(sums + (j + 2) * W + h * P::step, t2[h]);
      store(sums + (j + 3) * W + h * P::step, t3[h]);
    }
  }
  for (; j < columns; ++j) {
    const double* c = L + static_cast<std::int64_t>(j) * stride;
    C t[P::n];
    for (int h = 0; h < P::n; ++h) t[h] = C{};
    for (int r = 0; r < count; ++r) {
      const double* x = below + static_cast<std::int64_t>(r) * W;
      for (int h = 0; h < P::n; ++h) t[h] = Op::madd(t[h], c[r], load<C>(x + h * P::step));
    }
    for (int h = 0; h < P::n; ++h) store(sums + j * W + h * P::step, t[h]);
  }
}

// B's columns [first, first + W) <- A^-1 of them, in the work array Y (n x W) and the buffers.
template <int W, class Op>
inline void supernodal_solve(const SupernodalSolver& f, Eigen::Ref<Eigen::MatrixXd> B,
                             Eigen::Index first, double* Y, double* below, double* sums) {
  using P = Pack<W, Op::wide>;
  using C = typename P::C;
  const cholmod_factor& L = *f.factor;
  const std::int64_t n = static_cast<std::int64_t>(L.n);
  const auto* perm = static_cast<const int*>(L.Perm);
  const auto* super = static_cast<const int*>(L.super);
  const auto* pi = static_cast<const int*>(L.pi);
  const auto* px = static_cast<const int*>(L.px);
  const auto* s_rows = static_cast<const int*>(L.s);
  const auto* x = static_cast<const double*>(L.x);
  const auto nsuper = static_cast<std::int64_t>(L.nsuper);
  for (std::int64_t k = 0; k < n; ++k)
    for (int w = 0; w < W; ++w) Y[k * W + w] = B(perm[k], first + w);
  for (std::int64_t s = 0; s < nsuper; ++s) {  // L y = b
    const int k1 = super[s], nscol = super[s + 1] - k1, nsrow = pi[s + 1] - pi[s];
    // The rows below are scattered over Y: fetched while the diagonal block is solved.
    for (int e = pi[s] + nscol; e < pi[s + 1]; ++e)
      __builtin_prefetch(Y + static_cast<std::int64_t>(s_rows[e]) * W, 1);
    const double* Ls = x + px[s];
    double* ys = Y + static_cast<std::int64_t>(k1) * W;
    for (int j = 0; j < nscol; ++j) {  // the diagonal block, column by column
      const double* c = Ls + static_cast<std::int64_t>(j) * nsrow;
      C yj[P::n];
      for (int h = 0; h < P::n; ++h) {
        yj[h] = load<C>(ys + j * W + h * P::step) / c[j];
        store(ys + j * W + h * P::step, yj[h]);
      }
      for (int i = j + 1; i < nscol; ++i)
        for (int h = 0; h < P::n; ++h) {
          double* yi = ys + i * W + h * P::step;
          store(yi, Op::nmadd(load<C>(yi), c[i], yj[h]));
        }
    }
    if (nsrow > nscol)
      forward_below<W, Op>(Ls + nscol, nsrow, nscol, ys, nsrow - nscol, below,
                           s_rows + pi[s] + nscol, Y);
  }
  for (std::int64_t s = nsuper; s-- > 0;) {  // L^T x = y
    const int k1 = super[s], nscol = super[s + 1] - k1, nsrow = pi[s + 1] - pi[s];
    const int count = nsrow - nscol;
    const double* Ls = x + px[s];
    double* ys = Y + static_cast<std::int64_t>(k1) * W;
    const int* rows = s_rows + pi[s] + nscol;
    if (s > 0)  // the next supernode's rows below, fetched while this one is solved
      for (int e = pi[s - 1] + (super[s] - super[s - 1]); e < pi[s]; ++e)
        __builtin_prefetch(Y + static_cast<std::int64_t>(s_rows[e]) * W);
    for (int r = 0; r < count; ++r) {
      const double* source = Y + static_cast<std::int64_t>(rows[r]) * W;
      double* b = below + static_cast<std::int64_t>(r) * W;
      for (int h = 0; h < P::n; ++h) store(b + h * P::step, load<C>(source + h * P::step));
    }
    backward_below<W, Op>(Ls + nscol, nsrow, nscol, below, count, sums);
    for (int j = nscol; j-- > 0;) {  // the diagonal block, row by row of its transpose
      const double* c = Ls + static_cast<std::int64_t>(j) * nsrow;
      C acc[P::n];
      for (int h = 0; h < P::n; ++h)
        acc[h] = load<C>(ys + j * W + h * P::step) - load<C>(sums + j * W + h * P::step);
      for (int i = nscol; --i > j;)
        for (int h = 0; h < P::n; ++h)
          acc[h] = Op::nmadd(acc[h], c[i], load<C>(ys + i * W + h * P::step));
      for (int h = 0; h < P::n; ++h) store(ys + j * W + h * P::step, acc[h] / c[j]);
    }
  }
  for (std::int64_t k = 0; k < n; ++k)
    for (int w = 0; w < W; ++w) B(perm[k], first + w) = Y[k * W + w];
}

// B's columns [first, last) in passes of up to kSolveWidth columns, with a thread's work arrays.
template <class Op>
inline void solve_passes(const SupernodalSolver& f, Eigen::Ref<Eigen::MatrixXd> B,
                         Eigen::Index first, Eigen::Index last, double* Y, double* below,
                         double* sums) {
  while (first < last) {
    const Eigen::Index left = last - first;
    if (left >= 8) {
      supernodal_solve<8, Op>(f, B, first, Y, below, sums);
      first += 8;
    } else if (left >= 4) {
      supernodal_solve<4, Op>(f, B, first, Y, below, sums);
      first += 4;
    } else if (left >= 2) {
      supernodal_solve<2, Op>(f, B, first, Y, below, sums);
      first += 2;
    } else {
      supernodal_solve<1, Op>(f, B, first, Y, below, sums);
      first += 1;
    }
  }
}
