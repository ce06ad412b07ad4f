// Small dense algebra: batched MatMul and Gemm against a transposed constant B.
// Internal linkage (anonymous namespace); see kernels_impl.h.
#pragma once

#include "common.h"

namespace {

// ------------------------------------------------------------------ small dense algebra

void matmul(const Strided& a, const Strided& bm, const Strided& y, int64_t batch, int64_t m, int64_t k, int64_t n, const Exec& ex) {
  if (n == 1) {  // matrix-vector: dot products over k
    ex.pool->parallel_for(batch * m, [&](int64_t b, int64_t e, int) {
      for (int64_t it = b; it < e; ++it) {
        const int64_t bi = it / m, i = it % m;
        const int64_t oa = bi * a.st[0] + i * a.st[1], ob = bi * bm.st[0];
        double acc = 0;
        if (a.st[2] == 1 && bm.st[1] == 1) {
          R s = V::zero();
          for (int64_t kk = 0; kk < k; kk += VW) {
            const M mk = V::first(int(std::min<int64_t>(VW, k - kk)));
            s = V::fma(ld(a.dt, mk, a.p, oa + kk), ld(bm.dt, mk, bm.p, ob + kk), s);
          }
          acc = V::sum(s);
        } else {
          for (int64_t kk = 0; kk < k; ++kk) acc += double(ld1(a.dt, a.p, oa + kk * a.st[2])) * ld1(bm.dt, bm.p, ob + kk * bm.st[1]);
        }
        st1(y.dt, y.p, bi * y.st[0] + i * y.st[1], float(acc));
      }
    }, batch * m * k);
    return;
  }
  const int64_t jc = 256, chunks = (n + jc - 1) / jc;
  const bool vec = bm.st[2] == 1 && y.st[2] == 1;
  ex.pool->parallel_for(batch * m * chunks, [&](int64_t b, int64_t e, int) {
    for (int64_t it = b; it < e; ++it) {
      const int64_t c = it % chunks, i = (it / chunks) % m, bi = it / (chunks * m);
      const int64_t j0 = c * jc, j1 = std::min(n, j0 + jc);
      const int64_t oa = bi * a.st[0] + i * a.st[1], ob = bi * bm.st[0], oy = bi * y.st[0] + i * y.st[1];
      if (vec) {
        for (int64_t j = j0; j < j1; j += VW) {
          const M mj = V::first(int(std::min<int64_t>(VW, j1 - j)));
          R acc = V::zero();
          for (int64_t kk = 0; kk < k; ++kk)
            acc = V::fma(V::set1(ld1(a.dt, a.p, oa + kk * a.st[2])), ld(bm.dt, mj, bm.p, ob + kk * bm.st[1] + j), acc);
          st(y.dt, mj, y.p, oy + j, acc);
        }
      } else {
        for (int64_t j = j0; j < j1; ++j) {
          double acc = 0;
          for (int64_t kk = 0; kk < k; ++kk)
            acc += double(ld1(a.dt, a.p, oa + kk * a.st[2])) * ld1(bm.dt, bm.p, ob + kk * bm.st[1] + j * bm.st[2]);
          st1(y.dt, y.p, oy + j * y.st[2], float(acc));
        }
      }
    }
  }, batch * m * k * n);
}

void gemm_bt(const Strided& a, const float* bt, const float* c, float alpha, float beta, const Strided& y, int64_t m, int64_t k, int64_t n,
             const Exec& ex) {
  ex.pool->parallel_for(m * n, [&](int64_t b, int64_t e, int) {
    for (int64_t it = b; it < e; ++it) {
      const int64_t i = it / n, j = it % n;
      R s = V::zero();
      const float* br = bt + j * k;
      for (int64_t kk = 0; kk < k; kk += VW) {
        const M mk = V::first(int(std::min<int64_t>(VW, k - kk)));
        s = V::fma(ld(a.dt, mk, a.p, i * a.st[0] + kk), V::load(mk, br + kk), s);
      }
      float v = alpha * V::sum(s);
      if (c) v += beta * c[j];
      st1(y.dt, y.p, i * y.st[0] + j, v);
    }
  }, m * n * k);
}

}  // namespace
