// The fused attention blocks: squeeze-excite, ECA, coordinate attention, global-query attention.
// Internal linkage (anonymous namespace); see kernels_impl.h.
#pragma once

#include "common.h"
#include "reduce.h"

namespace {

// ------------------------------------------------------------------ fused attention blocks

inline void scale_planes(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t hw, const float* s, const Exec& ex) {
  ex.pool->parallel_for(n * c, [&](int64_t b, int64_t e, int) {
    for (int64_t it = b; it < e; ++it) {
      const int64_t ni = it / c, ci = it % c;
      const int64_t ox = ni * x.sn + ci * x.sc, oy = ni * y.sn + ci * y.sc;
      const R vs = V::set1(s[it]);
      for (int64_t i = 0; i < hw; i += VW) {
        const int lanes = int(std::min<int64_t>(VW, hw - i));
        const M m = V::first(lanes);
        st(y.dt, m, y.p, oy + i, V::mul(ld(x.dt, m, x.p, ox + i), vs));
      }
    }
  }, n * c * hw);
}

inline void pool_into(const Planes& x, int64_t n, int64_t c, int64_t hw, float* out, const Exec& ex) {
  ex.pool->parallel_for(n * c, [&](int64_t b, int64_t e, int) {
    for (int64_t it = b; it < e; ++it)
      out[it] = float(double(plane_sum(x.dt, x.p, (it / c) * x.sn + (it % c) * x.sc, hw)) / double(hw));
  }, n * c * hw);
}

// C[r][j] = bias[r] + sum_k A[r][k] * B[k][j] for r < rows, j < N (A row-major K wide, B and C with
// row strides ldb / ldc), vectorised over j, rows split across the pool: the small dense layers of
// the attention blocks (SE's two FCs, CA's shared 1x1 conv and its two heads).
inline void small_gemm(const float* A, const float* B, int64_t ldb, const float* bias, float* C, int64_t ldc, int64_t rows, int64_t K,
                       int64_t N, const Exec& ex) {
  ex.pool->parallel_for(rows, [&](int64_t rb, int64_t re, int) {
    for (int64_t r = rb; r < re; ++r) {
      const float* a = A + r * K;
      for (int64_t j0 = 0; j0 < N; j0 += 4 * VW) {
        R acc[4] = {V::zero(), V::zero(), V::zero(), V::zero()};
        M m[4];
        const int nv = int(std::min<int64_t>(4, (N - j0 + VW - 1) / VW));
        for (int v = 0; v < nv; ++v) m[v] = V::first(int(std::min<int64_t>(VW, N - j0 - v * VW)));
        for (int64_t k = 0; k < K; ++k) {
          const R ak = V::set1(a[k]);
          const float* b = B + k * ldb + j0;
          for (int v = 0; v < nv; ++v) acc[v] = V::fma(ak, V::load(m[v], b + v * VW), acc[v]);
        }
        const R bv = V::set1(bias ? bias[r] : 0.f);
        for (int v = 0; v < nv; ++v) V::store(m[v], C + r * ldc + j0 + v * VW, V::add(acc[v], bv));
      }
    }
  }, rows * K * N);
}

// y[r] = bias[r] + dot(A[r][:], x) for r < rows (A row-major K wide), rows split across the pool.
inline void small_matvec(const float* A, const float* x, const float* bias, float* y, int64_t rows, int64_t K, const Exec& ex) {
  ex.pool->parallel_for(rows, [&](int64_t rb, int64_t re, int) {
    for (int64_t r = rb; r < re; ++r) {
      const float* a = A + r * K;
      R a0 = V::zero(), a1 = V::zero();
      int64_t k = 0;
      for (; k + 2 * VW <= K; k += 2 * VW) {
        a0 = V::fma(V::load(a + k), V::load(x + k), a0);
        a1 = V::fma(V::load(a + k + VW), V::load(x + k + VW), a1);
      }
      for (; k < K; k += VW) {
        const M m = V::first(int(std::min<int64_t>(VW, K - k)));
        a0 = V::fma(V::load(m, a + k), V::load(m, x + k), a0);
      }
      y[r] = bias[r] + V::sum(V::add(a0, a1));
    }
  }, rows * K);
}

// v[i] = act(v[i]) for i < n, in place.
inline void act_inplace(float* v, int64_t n, const Act& act) {
  for (int64_t i = 0; i < n; i += VW) {
    const M m = V::first(int(std::min<int64_t>(VW, n - i)));
    V::store(m, v + i, act_apply(V::load(m, v + i), act));
  }
}
inline void sigmoid_inplace(float* v, int64_t n) {
  for (int64_t i = 0; i < n; i += VW) {
    const M m = V::first(int(std::min<int64_t>(VW, n - i)));
    V::store(m, v + i, vsigmoid(V::load(m, v + i)));
  }
}

// The squeeze-excite scale of each (image, channel) into scale[n*c]: pooled (n*c) and hidden (s)
// in thread 0's scratch. psum (or null: x is pooled here): the planes' sums as row-block partials,
// psum[(image * c + channel) * row_blocks + block], added in that order.
inline void se_scale(const Planes& x, int64_t n, int64_t c, int64_t hw, int64_t s, const float* w1, const float* b1, const float* w2,
                     const float* b2, const Act& act, const Act& gate, float* scale, const Exec& ex, const float* psum = nullptr,
                     int64_t row_blocks = 1) {
  float* pooled = ex.scratch[0];          // n*c
  float* hidden = pooled + n * c;         // s
  if (psum) {
    for (int64_t i = 0; i < n * c; ++i) {
      double t = 0;
      for (int64_t r = 0; r < row_blocks; ++r) t += psum[i * row_blocks + r];
      pooled[i] = float(t / double(hw));
    }
  } else {
    pool_into(x, n, c, hw, pooled, ex);
  }
  for (int64_t ni = 0; ni < n; ++ni) {
    small_matvec(w1, pooled + ni * c, b1, hidden, s, c, ex);
    act_inplace(hidden, s, act);
    small_matvec(w2, hidden, b2, scale + ni * c, c, s, ex);
    act_inplace(scale + ni * c, c, gate);
  }
}

void squeeze_excite(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t hw, int64_t s, const float* w1, const float* b1,
                    const float* w2, const float* b2, const Act& act, const Act& gate, const Exec& ex) {
  float* scale = ex.scratch[0] + n * c + s;  // after se_scale's pooled and hidden
  se_scale(x, n, c, hw, s, w1, b1, w2, b2, act, gate, scale, ex);
  scale_planes(x, y, n, c, hw, scale, ex);
}

void eca(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t hw, const float* w, int64_t k, int64_t pad, const Exec& ex) {
  float* pooled = ex.scratch[0];
  float* scale = pooled + n * c;
  pool_into(x, n, c, hw, pooled, ex);
  for (int64_t ni = 0; ni < n; ++ni)
    for (int64_t ci = 0; ci < c; ++ci) {
      double acc = 0;
      for (int64_t kk = 0; kk < k; ++kk) {
        const int64_t ic = ci - pad + kk;
        if (ic >= 0 && ic < c) acc += double(w[kk]) * pooled[ni * c + ic];
      }
      scale[ni * c + ci] = float(1.0 / (1.0 + std::exp(-double(float(acc)))));
    }
  scale_planes(x, y, n, c, hw, scale, ex);
}

void coord_attention(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t h, int64_t w, int64_t m, const float* w1,
                     const float* b1, const float* wh, const float* bh, const float* ww, const float* bw, const Act& act, const Exec& ex) {
  const int64_t P = h + w;
  float* pooled = ex.scratch[0];  // c*P
  float* hid = pooled + c * P;    // m*P
  float* att = hid + m * P;       // c*P: a_h then a_w
  for (int64_t ni = 0; ni < n; ++ni) {
    // directional means: [c][0..h) mean over w, [c][h..h+w) mean over h
    ex.pool->parallel_for(c, [&](int64_t b, int64_t e, int) {
      for (int64_t ci = b; ci < e; ++ci) {
        const int64_t o = ni * x.sn + ci * x.sc;
        float* ph = pooled + ci * P;
        float* pw = ph + h;
        for (int64_t i = 0; i < w; ++i) pw[i] = 0.f;
        for (int64_t hh = 0; hh < h; ++hh) {
          R rs = V::zero();
          for (int64_t i = 0; i < w; i += VW) {
            const M mm = V::first(int(std::min<int64_t>(VW, w - i)));
            const R v = ld(x.dt, mm, x.p, o + hh * w + i);
            rs = V::add(rs, v);
            V::store(mm, pw + i, V::add(V::load(mm, pw + i), v));
          }
          ph[hh] = V::sum(rs) / float(w);
        }
        for (int64_t i = 0; i < w; ++i) pw[i] /= float(h);
      }
    }, c * h * w);
    small_gemm(w1, pooled, P, b1, hid, P, m, c, P, ex);
    act_inplace(hid, m * P, act);
    small_gemm(wh, hid, P, bh, att, P, c, m, h, ex);
    small_gemm(ww, hid + h, P, bw, att + h, P, c, m, w, ex);
    sigmoid_inplace(att, c * P);
    ex.pool->parallel_for(c * h, [&](int64_t b, int64_t e, int) {
      for (int64_t it = b; it < e; ++it) {
        const int64_t ci = it / h, hh = it % h;
        const int64_t ox = ni * x.sn + ci * x.sc + hh * w, oy = ni * y.sn + ci * y.sc + hh * w;
        const R ah = V::set1(att[ci * P + hh]);
        const float* aw = att + ci * P + h;
        for (int64_t i = 0; i < w; i += VW) {
          const M mm = V::first(int(std::min<int64_t>(VW, w - i)));
          st(y.dt, mm, y.p, oy + i, V::mul(V::mul(ld(x.dt, mm, x.p, ox + i), V::load(mm, aw + i)), ah));
        }
      }
    }, c * h * w);
  }
}

void global_query_attention(const Strided& q, const Planes& k, const Planes& v, const Strided& y, int64_t b, int64_t d, int64_t n,
                            float scale, const Exec& ex) {
  const int T = ex.pool->threads();
  float* score = ex.scratch[0];  // n
  float* part = score + n;       // partial max / sum per chunk (at most T chunks each)
  float* qv = part + 2 * T;      // d
  const int64_t chunk = std::max<int64_t>(VW * 64, (n + T - 1) / T);
  const int64_t chunks = (n + chunk - 1) / chunk;  // <= T
  // Partials are kept per chunk, not per participant: the pool's chunks go to whichever thread claims
  // them first, so per-thread sums would change their rounding from run to run.
  for (int64_t bi = 0; bi < b; ++bi) {
    for (int64_t c = 0; c < d; ++c) qv[c] = ld1(q.dt, q.p, bi * q.st[0] + c * q.st[1]) * scale;
    ex.pool->parallel_for(chunks, [&](int64_t cb, int64_t ce, int) {
      for (int64_t ch = cb; ch < ce; ++ch) {
        float mx = -INFINITY;
        const int64_t p0 = ch * chunk, p1 = std::min(n, p0 + chunk);
        for (int64_t p = p0; p < p1; p += VW) {
          const int lanes = int(std::min<int64_t>(VW, p1 - p));
          const M mm = V::first(lanes);
          R acc = V::zero();
          for (int64_t c = 0; c < d; ++c) acc = V::fma(V::set1(qv[c]), ld(k.dt, mm, k.p, bi * k.sn + c * k.sc + p), acc);
          V::store(mm, score + p, acc);
          for (int l = 0; l < lanes; ++l) mx = std::max(mx, score[p + l]);
        }
        part[ch] = mx;
      }
    }, n * d);
    float mx = -INFINITY;
    for (int64_t ch = 0; ch < chunks; ++ch) mx = std::max(mx, part[ch]);
    ex.pool->parallel_for(chunks, [&](int64_t cb, int64_t ce, int) {
      const R vm = V::set1(mx);
      for (int64_t ch = cb; ch < ce; ++ch) {
        R s = V::zero();
        const int64_t p0 = ch * chunk, p1 = std::min(n, p0 + chunk);
        for (int64_t p = p0; p < p1; p += VW) {
          const int lanes = int(std::min<int64_t>(VW, p1 - p));
          const M mm = V::first(lanes);
          R e = vexp(V::sub(V::load(mm, score + p), vm));
          V::store(mm, score + p, e);
          if (lanes < VW) {
            alignas(64) float t[VW];
            V::store(t, e);
            for (int l = lanes; l < VW; ++l) t[l] = 0.f;
            e = V::load(t);
          }
          s = V::add(s, e);
        }
        part[T + ch] = V::sum(s);
      }
    }, n * 8);
    double sum = 0;
    for (int64_t ch = 0; ch < chunks; ++ch) sum += part[T + ch];
    const float inv = float(1.0 / sum);
    ex.pool->parallel_for(d, [&](int64_t cb, int64_t ce, int) {
      for (int64_t c = cb; c < ce; ++c) {
        R acc = V::zero();
        for (int64_t p = 0; p < n; p += VW) {
          const M mm = V::first(int(std::min<int64_t>(VW, n - p)));
          acc = V::fma(ld(v.dt, mm, v.p, bi * v.sn + c * v.sc + p), V::load(mm, score + p), acc);
        }
        st1(y.dt, y.p, bi * y.st[0] + c * y.st[1], V::sum(acc) * inv);
      }
    }, n * d);
  }
}

}  // namespace
