// Bilinear / nearest resize over planes (source indices and weights precomputed per coordinate).
// Internal linkage (anonymous namespace); see kernels_impl.h.
#pragma once

#include "common.h"

namespace {

// ------------------------------------------------------------------ resize

void resize(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t h, int64_t w, int64_t oh, int64_t ow, const ResizeTables& t,
            bool nearest, const Exec& ex) {
  ex.pool->parallel_for(n * c * oh, [&](int64_t b, int64_t e, int tid) {
    float* tmp = ex.scratch[tid];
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
      } else if (y.dt == DType::F32) {
        float* yo = static_cast<float*>(y.p) + oy_;
        for (int64_t j = 0; j < ow; ++j) {
          const float a = tmp[t.x0[j]], bb = tmp[t.x1[j]];
          yo[j] = a + t.wx[j] * (bb - a);
        }
      } else {  // FP16 output: blend into a float row, convert a vector at a time
        float* row = tmp + ((w + 15) / 16) * 16;
        for (int64_t j = 0; j < ow; ++j) {
          const float a = tmp[t.x0[j]], bb = tmp[t.x1[j]];
          row[j] = a + t.wx[j] * (bb - a);
        }
        for (int64_t j = 0; j < ow; j += VW) {
          const M m = V::first(int(std::min<int64_t>(VW, ow - j)));
          st(y.dt, m, y.p, oy_ + j, V::load(m, row + j));
        }
      }
    }
  }, n * c * oh * ow);
}

}  // namespace
