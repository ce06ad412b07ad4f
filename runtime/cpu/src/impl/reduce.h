// Reductions and row normalisations: global average pool, mean over a middle axis, softmax and
// layer norm over contiguous rows.
// Internal linkage (anonymous namespace); see kernels_impl.h.
#pragma once

#include "common.h"

namespace {

// ------------------------------------------------------------------ reductions

inline float plane_sum(DType dt, const void* p, int64_t off, int64_t len) {
  R a0 = V::zero(), a1 = V::zero(), a2 = V::zero(), a3 = V::zero();
  int64_t i = 0;
  for (; i + 4 * VW <= len; i += 4 * VW) {
    a0 = V::add(a0, ld(dt, p, off + i));
    a1 = V::add(a1, ld(dt, p, off + i + VW));
    a2 = V::add(a2, ld(dt, p, off + i + 2 * VW));
    a3 = V::add(a3, ld(dt, p, off + i + 3 * VW));
  }
  for (; i < len; i += VW) a0 = V::add(a0, ld(dt, V::first(int(std::min<int64_t>(VW, len - i))), p, off + i));
  return V::sum(V::add(V::add(a0, a1), V::add(a2, a3)));
}

void global_avg_pool(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t hw, const Exec& ex) {
  ex.pool->parallel_for(n * c, [&](int64_t b, int64_t e, int) {
    for (int64_t it = b; it < e; ++it) {
      const int64_t ni = it / c, ci = it % c;
      st1(y.dt, y.p, ni * y.sn + ci * y.sc, float(double(plane_sum(x.dt, x.p, ni * x.sn + ci * x.sc, hw)) / double(hw)));
    }
  }, n * c * hw);
}

void reduce_mean3(const Strided& x, const Strided& y, int64_t outer, int64_t mid, int64_t inner, const Exec& ex) {
  const float inv = float(1.0 / double(mid));
  if (inner == 1) {
    ex.pool->parallel_for(outer, [&](int64_t b, int64_t e, int) {
      for (int64_t o = b; o < e; ++o) st1(y.dt, y.p, o * y.st[0], plane_sum(x.dt, x.p, o * x.st[0], mid) * inv);
    }, outer * mid);
    return;
  }
  const int64_t chunks = (inner + VW - 1) / VW;
  ex.pool->parallel_for(outer * chunks, [&](int64_t b, int64_t e, int) {
    for (int64_t it = b; it < e; ++it) {
      const int64_t o = it / chunks, i = (it % chunks) * VW;
      const int lanes = int(std::min<int64_t>(VW, inner - i));
      const M m = V::first(lanes);
      R acc = V::zero();
      for (int64_t k = 0; k < mid; ++k) acc = V::add(acc, ld(x.dt, m, x.p, o * x.st[0] + k * x.st[1] + i));
      st(y.dt, m, y.p, o * y.st[0] + i, V::mul(acc, V::set1(inv)));
    }
  }, outer * mid * inner);
}

inline float row_max(DType dt, const void* p, int64_t off, int64_t len) {
  R mx = V::set1(-INFINITY);
  for (int64_t i = 0; i < len; i += VW) {
    const int lanes = int(std::min<int64_t>(VW, len - i));
    R v = ld(dt, V::first(lanes), p, off + i);
    if (lanes < VW) {
      alignas(64) float t[VW];
      V::store(t, v);
      for (int l = lanes; l < VW; ++l) t[l] = -INFINITY;
      v = V::load(t);
    }
    mx = V::max(mx, v);
  }
  return V::hmax(mx);
}

void softmax_row(const Strided& x, const Strided& y, int64_t ox, int64_t oy, int64_t len) {
  const float mx = row_max(x.dt, x.p, ox, len);
  R sum = V::zero();
  const R vm = V::set1(mx);
  // pass 2 writes exp to y in FP32 accumulation; y may be FP16, so recompute in pass 3 for accuracy
  for (int64_t i = 0; i < len; i += VW) {
    const int lanes = int(std::min<int64_t>(VW, len - i));
    const M m = V::first(lanes);
    R e = vexp(V::sub(ld(x.dt, m, x.p, ox + i), vm));
    if (lanes < VW) {
      alignas(64) float t[VW];
      V::store(t, e);
      for (int l = lanes; l < VW; ++l) t[l] = 0.f;
      e = V::load(t);
    }
    sum = V::add(sum, e);
  }
  const R inv = V::set1(1.f / V::sum(sum));
  for (int64_t i = 0; i < len; i += VW) {
    const int lanes = int(std::min<int64_t>(VW, len - i));
    const M m = V::first(lanes);
    st(y.dt, m, y.p, oy + i, V::mul(vexp(V::sub(ld(x.dt, m, x.p, ox + i), vm)), inv));
  }
}

void softmax_rows(const Strided& x, const Strided& y, int64_t rows, int64_t len, const Exec& ex) {
  ex.pool->parallel_for(rows, [&](int64_t b, int64_t e, int) {
    for (int64_t r = b; r < e; ++r) softmax_row(x, y, r * x.st[0], r * y.st[0], len);
  }, rows * len * 8);
}

void layer_norm_rows(const Strided& x, const Strided& y, int64_t rows, int64_t len, float eps, const float* scale, const float* bias,
                     const Exec& ex) {
  ex.pool->parallel_for(rows, [&](int64_t b, int64_t e, int) {
    for (int64_t r = b; r < e; ++r) {
      const int64_t ox = r * x.st[0], oy = r * y.st[0];
      double mean = 0, var = 0;
      for (int64_t i = 0; i < len; ++i) mean += ld1(x.dt, x.p, ox + i);
      mean /= double(len);
      for (int64_t i = 0; i < len; ++i) {
        const double dv = ld1(x.dt, x.p, ox + i) - mean;
        var += dv * dv;
      }
      var /= double(len);
      const float inv = float(1.0 / std::sqrt(var + double(eps))), mf = float(mean);
      for (int64_t i = 0; i < len; ++i) {
        float v = (ld1(x.dt, x.p, ox + i) - mf) * inv;
        if (scale) v *= scale[i];
        if (bias) v += bias[i];
        st1(y.dt, y.p, oy + i, v);
      }
    }
  }, rows * len * 4);
}

}  // namespace
