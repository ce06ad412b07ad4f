// Bilinear / nearest resize over planes (source indices and weights precomputed per coordinate).
// Internal linkage (anonymous namespace); see kernels_impl.h.
#pragma once

#include "common.h"

namespace {

// ------------------------------------------------------------------ resize

// The half-pixel x2 horizontal pass over a row t[-1 .. w] whose ends are replicated (t[-1] = t[0], t[w] = t[w-1]):
// out[2i] = t[i-1] + 0.75 (t[i] - t[i-1]) and out[2i+1] = t[i] + 0.25 (t[i+1] - t[i]), which is the table's formula
// at every j, the clamped ends included (there the replicated neighbour makes the weight irrelevant).
inline void up2x_row(const float* t, int64_t w, float* out) {
  const R q3 = V::set1(0.75f), q1 = V::set1(0.25f);
  int64_t i = 0;
  for (; i + VW <= w; i += VW) {
    const R l = V::load(t + i - 1), c = V::load(t + i), r = V::load(t + i + 1);
    V::store_interleave(out + 2 * i, V::fma(q3, V::sub(c, l), l), V::fma(q1, V::sub(r, c), c));
  }
  for (; i < w; ++i) {
    out[2 * i] = t[i - 1] + 0.75f * (t[i] - t[i - 1]);
    out[2 * i + 1] = t[i] + 0.25f * (t[i + 1] - t[i]);
  }
}

// One output row at a time: the vertical blend of two source rows into a float row (vectors), then the horizontal
// pass (vectors for the x2 pattern, else per element through the tables). Scratch: resize_scratch_floats(w, ow).
void resize(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t /*h: in the y tables*/, int64_t w, int64_t oh, int64_t ow, const ResizeTables& t,
            bool nearest, const Exec& ex) {
  ex.pool->parallel_for(n * c * oh, [&](int64_t b, int64_t e, int tid) {
    float* tmp = ex.scratch[tid] + 16;  // tmp[-1] and tmp[w] hold the replicated ends for the x2 pass
    float* row = tmp + ((w + 1 + 15) / 16) * 16;
    for (int64_t it = b; it < e; ++it) {
      const int64_t oy = it % oh, pl = it / oh, ni = pl / c, ci = pl % c;
      const int64_t ox_ = ni * x.sn + ci * x.sc, oy_ = ni * y.sn + ci * y.sc + oy * ow;
      const int64_t r0 = ox_ + int64_t(t.y0[oy]) * w, r1 = ox_ + int64_t(t.y1[oy]) * w;
      if (nearest) {
        for (int64_t i = 0; i < w; ++i) tmp[i] = ld1(x.dt, x.p, r0 + i);
      } else {
        const R wy = V::set1(t.wy[oy]);
        for (int64_t i = 0; i < w; i += VW) {
          const M m = V::first(int(std::min<int64_t>(VW, w - i)));
          const R a = ld(x.dt, m, x.p, r0 + i), bb = ld(x.dt, m, x.p, r1 + i);
          V::store(m, tmp + i, V::fma(wy, V::sub(bb, a), a));
        }
      }
      if (nearest) {
        for (int64_t j = 0; j < ow; ++j) st1(y.dt, y.p, oy_ + j, tmp[t.x0[j]]);
        continue;
      }
      float* out = y.dt == DType::F32 ? static_cast<float*>(y.p) + oy_ : row;  // FP16: blend into a float row first
      if (t.up2x) {
        tmp[-1] = tmp[0];
        tmp[w] = tmp[w - 1];
        up2x_row(tmp, w, out);
      } else {
        for (int64_t j = 0; j < ow; ++j) {
          const float a = tmp[t.x0[j]], bb = tmp[t.x1[j]];
          out[j] = a + t.wx[j] * (bb - a);
        }
      }
      if (y.dt != DType::F32)
        for (int64_t j = 0; j < ow; j += VW) {
          const M m = V::first(int(std::min<int64_t>(VW, ow - j)));
          st(y.dt, m, y.p, oy_ + j, V::load(m, row + j));
        }
    }
  }, n * c * oh * ow);
}

}  // namespace
