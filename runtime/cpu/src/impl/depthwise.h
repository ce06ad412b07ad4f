// Depthwise convolution (groups == Cin == Cout): compile-time kernel size and stride for the
// interior, masked vectors at borders and tails.
// Internal linkage (anonymous namespace); see kernels_impl.h.
#pragma once

#include "common.h"

namespace {

// ------------------------------------------------------------------ depthwise convolution

constexpr int DWV = 4;  // vectors per output row chunk (independent accumulators)
// The narrow-plane path (dw_plane): output rows up to kDwNarrowMax (kernels.h) wide, and a row buffer
// up to this many floats (32 KB of stack; a 5x5 over a whole 12x39 plane takes 16 rows of 64).
constexpr int64_t kDwBufFloats = 8192;

template <typename TX>
inline R dw_load(const TX* row, int64_t iw0, int sw, int64_t w, int lanes_out, bool interior) {
  if (sw == 1) {
    if (interior) return V::load(row + iw0);
    const int lo = int(std::clamp<int64_t>(-iw0, 0, VW)), hi = int(std::clamp<int64_t>(w - iw0, 0, std::min(VW, lanes_out)));
    return lo >= hi ? V::zero() : V::load(V::range(lo, hi), row + iw0);
  }
  if (sw == 2) {
    if (interior) return V::load_s2(V::first(VW), row + iw0);
    const int lo = int(std::clamp<int64_t>((-iw0 + 1) / 2, 0, VW));
    const int hi = int(std::clamp<int64_t>(iw0 >= w ? 0 : (w - 1 - iw0) / 2 + 1, 0, std::min(VW, lanes_out)));
    return lo >= hi ? V::zero() : V::load_s2(V::range(lo, hi), row + iw0);
  }
  alignas(64) float t[VW];
  for (int l = 0; l < VW; ++l) {
    const int64_t iw = iw0 + int64_t(l) * sw;
    t[l] = (l < lanes_out && iw >= 0 && iw < w) ? ldt(row + iw) : 0.f;
  }
  return V::load(t);
}

// One output vector of a depthwise conv, any geometry (borders, tails, unusual strides).
template <typename TX>
inline R dw_vec_generic(const ConvDesc& d, const TX* xc, const float* wc, R bias, int64_t oh, int64_t ow) {
  R acc = bias;
  const int lanes = int(std::min<int64_t>(VW, d.ow - ow));
  for (int kh = 0; kh < d.kh; ++kh) {
    const int64_t ih = oh * d.sh - d.pt + int64_t(kh) * d.dh;
    if (ih < 0 || ih >= d.h) continue;
    const TX* row = xc + ih * d.w;
    for (int kw = 0; kw < d.kw; ++kw)
      acc = V::fma(V::set1(wc[kh * d.kw + kw]), dw_load<TX>(row, ow * d.sw - d.pl + int64_t(kw) * d.dw, d.sw, d.w, lanes, false), acc);
  }
  return acc;
}

// One border (or narrow-row) output vector with compile-time K and S: the column masks depend on
// the tap column only, so they are computed once per vector, not per (row, tap).
template <int K, int S, typename TX>
inline R dw_vec_masked(const ConvDesc& d, const TX* xc, const float* wc, R bias, int64_t oh, int64_t ow) {
  const int lanes = int(std::min<int64_t>(VW, d.ow - ow));
  M m[K];
  for (int kw = 0; kw < K; ++kw) {
    const int64_t iw0 = ow * S - d.pl + kw;
    int lo, hi;
    if constexpr (S == 1) {
      lo = int(std::clamp<int64_t>(-iw0, 0, VW));
      hi = int(std::clamp<int64_t>(d.w - iw0, 0, lanes));
    } else {
      lo = int(std::clamp<int64_t>((-iw0 + 1) / 2, 0, VW));
      hi = int(std::clamp<int64_t>(iw0 >= d.w ? 0 : (d.w - 1 - iw0) / 2 + 1, 0, lanes));
    }
    m[kw] = V::range(lo, std::max(lo, hi));
  }
  R acc = bias;
  for (int kh = 0; kh < K; ++kh) {
    const int64_t ih = oh * d.sh - d.pt + kh;
    if (ih < 0 || ih >= d.h) continue;
    const TX* row = xc + ih * d.w + ow * S - d.pl;
    const float* w = wc + kh * K;
    for (int kw = 0; kw < K; ++kw) {
      if constexpr (S == 1) acc = V::fma(V::set1(w[kw]), V::load(m[kw], row + kw), acc);
      else acc = V::fma(V::set1(w[kw]), V::load_s2(m[kw], row + kw), acc);
    }
  }
  return acc;
}

template <int S, typename TX>
inline R load_s(const TX* p) {
  if constexpr (S == 1) return V::load(p);
  else return V::load_s2_all(p);  // the interior leaves p[2 VW - 1] inside the row (dw_plane)
}

// Interior of a row: NVV vectors, compile-time kernel size and stride, all taps in bounds. Even and
// odd kernel rows accumulate separately, so that 2 NVV FMA chains hide the FMA latency (a narrow
// plane's 1-3 vectors per row were bound by one chain of K * K dependent FMAs).
template <int K, int S, int NVV, typename TX>
VILRT_HOT_INLINE void dw_interior(const TX* const* rows, int nrows, const float* wc, int kh0, R bias, int64_t iw0, R (&acc)[DWV]) {
  R a0[NVV], a1[NVV];
  for (int j = 0; j < NVV; ++j) {
    a0[j] = bias;
    a1[j] = V::zero();
  }
  auto row_taps = [&](int r, R (&a)[NVV]) __attribute__((always_inline)) {
    const TX* row = rows[r] + iw0;
    const float* w = wc + (kh0 + r) * K;
    if constexpr (S == 2 && VW >= 4 && K <= 7) {
      // Stride 2: each run of 2 VW inputs is split into its even and odd elements once; tap kw is
      // the evens (kw even) or odds, kw / 2 lanes on (V::shift_lanes into the next run), instead
      // of one stride-2 load (2 loads, 1 permute) per tap. The K - 1 inputs after the last run are
      // within the interior's bounds (masked loads: nothing past them is read).
      R e[NVV + 1], o[NVV + 1];
      for (int j = 0; j < NVV; ++j) V::deinterleave(V::load(row + j * 2 * VW), V::load(row + j * 2 * VW + VW), e[j], o[j]);
      constexpr int T = K - 1;
      const TX* q = row + NVV * 2 * VW;
      if constexpr (T > VW) V::deinterleave(V::load(q), V::load(V::first(T - VW), q + VW), e[NVV], o[NVV]);
      else V::deinterleave(V::load(V::first(T), q), V::zero(), e[NVV], o[NVV]);
      static_for<K>([&](auto kc) __attribute__((always_inline)) {
        constexpr int kw = decltype(kc)::value;
        const R wv = V::set1(w[kw]);
        for (int j = 0; j < NVV; ++j) {
          const R x = kw % 2 == 0 ? V::template shift_lanes<kw / 2>(e[j], e[j + 1]) : V::template shift_lanes<kw / 2>(o[j], o[j + 1]);
          a[j] = V::fma(wv, x, a[j]);
        }
      });
    } else if constexpr (S == 1 && VW >= 4 && K <= 7) {
      // Stride 1: one load per vector of inputs; tap kw is the vector kw lanes on (V::shift_lanes
      // across the next), instead of K unaligned loads (most of them split over two cache lines).
      constexpr int T = K - 1, NX = NVV + (T + VW - 1) / VW;  // vectors, with the T inputs after the last
      R v[NX + 1];
      for (int j = 0; j < NVV; ++j) v[j] = V::load(row + j * VW);
      for (int j = NVV; j < NX; ++j) {
        const int left = T - (j - NVV) * VW;
        v[j] = V::load(V::first(left), row + j * VW);
      }
      v[NX] = V::zero();
      static_for<K>([&](auto kc) __attribute__((always_inline)) {
        constexpr int kw = decltype(kc)::value;
        const R wv = V::set1(w[kw]);
        for (int j = 0; j < NVV; ++j) a[j] = V::fma(wv, V::template shift_lanes<kw % VW>(v[j + kw / VW], v[j + kw / VW + 1]), a[j]);
      });
    } else {
      for (int kw = 0; kw < K; ++kw) {
        const R wv = V::set1(w[kw]);
        for (int j = 0; j < NVV; ++j) a[j] = V::fma(wv, load_s<S>(row + j * VW * S + kw), a[j]);
      }
    }
  };
  int r = 0;
  for (; r + 1 < nrows; r += 2) {
    row_taps(r, a0);
    row_taps(r + 1, a1);
  }
  if (r < nrows) row_taps(r, a0);
  for (int j = 0; j < NVV; ++j) acc[j] = V::add(a0[j], a1[j]);
}

// Activation and epilogue over n raw outputs of one row (the activation's switch once per row).
constexpr int64_t kDwRowFloats = 1024;  // outputs per row segment (4 KB of stack)
// POOL: also returns the sum of the stored values (FP32, before any FP16 rounding).
template <typename TY, bool POOL = false>
float dw_row_epilogue(const float* ob, int64_t n, TY* y, const Act& act, const Epi& epi, int64_t ro, int64_t ao, int64_t bo) {
  R sum = V::zero();
  with_act(act, [&](auto f) VILRT_HOT_INLINE_LAMBDA {
    int64_t i = 0;
    for (; i + VW <= n; i += VW) {
      const R v = epi.apply(f(V::load(ob + i)), 0, ro + i, ao + i, bo + i, V::first(VW), true);
      if constexpr (POOL) sum = V::add(sum, v);
      V::store(y + i, v);
    }
    if (i < n) {
      const M m = V::first(int(n - i));
      const R v = epi.apply(f(V::load(ob + i)), 0, ro + i, ao + i, bo + i, m, false);
      if constexpr (POOL) {  // lanes past n are not outputs
        alignas(64) float t[VW];
        V::store(t, v);
        sum = V::add(sum, V::load(m, t));
      }
      V::store(m, y + i, v);
    }
  });
  return POOL ? V::sum(sum) : 0.f;
}

template <int K, int S, typename TX, typename TY>
void dw_plane(const ConvDesc& d, const ConvArgs& args, const Epi& epi, const float* wt, const float* bias, int64_t n, int64_t c, int64_t oh0,
              int64_t oh1, float* psum) {
  const TX* xc = static_cast<const TX*>(args.x.p) + n * args.x.sn + c * args.x.sc;
  TY* yc = static_cast<TY*>(args.y.p) + n * args.y.sn + c * args.y.sc;
  const float* wc = wt + c * d.kh * d.kw;
  const R bv = V::set1(bias[c]);
  const int64_t ro = n * args.res.sn + c * args.res.sc, ao = n * args.blend_a.sn + c * args.blend_a.sc,
                bo = n * args.blend_b.sn + c * args.blend_b.sc;
  // Output vectors collect raw in a row buffer; each row (segment) then gets its activation and
  // epilogue in one loop (dw_row_epilogue). Applied per vector, the activation's switch and the call
  // GCC made of it (every vector register saved around it) cost as much as the taps.
  alignas(64) float ob[kDwRowFloats + VW];
  int64_t seg0 = 0, end = 0;  // ob holds the raw outputs [seg0, end) of the current row
  double pooled = 0;  // psum: the sum of this call's stored outputs
  auto flush = [&](int64_t oh) {
    const int64_t pix = oh * d.ow + seg0;
    if (psum) pooled += dw_row_epilogue<TY, true>(ob, end - seg0, yc + pix, d.act, epi, ro + pix, ao + pix, bo + pix);
    else dw_row_epilogue<TY>(ob, end - seg0, yc + pix, d.act, epi, ro + pix, ao + pix, bo + pix);
    seg0 = end;
  };
  auto emit = [&](R v, int64_t oh, int64_t ow) VILRT_HOT_INLINE_LAMBDA {
    if (ow - seg0 + VW > kDwRowFloats) flush(oh);
    V::store(ob + (ow - seg0), v);
    end = std::min<int64_t>(ow + VW, d.ow);
  };
  auto row_done = [&](int64_t oh) {
    if (end > seg0) flush(oh);
    seg0 = end = 0;
  };
  const bool fast = K > 0 && d.dw == 1 && d.dh == 1;
  // interior vector starts: ow*S - pl >= 0 and (ow + VW - 1)*S - pl + K - 1 <= w - 1, and for
  // S = 2 one element more (the unmasked stride-2 load reads p[0 .. 2 VW))
  int64_t lo = fast ? (d.pl + S - 1) / S : d.ow, hi = lo;
  if (fast) {
    const int64_t last = (d.w - K + d.pl - (S - 1)) / S - (VW - 1);  // largest interior vector start
    hi = std::min<int64_t>(d.ow - VW + 1, last + 1);
    if (hi < lo) hi = lo;
  }
  if constexpr (K > 0) {
    // Narrow planes (LiteViLNet's 12x39 and 24x78 maps, where border vectors were most of each
    // row): the rows this call needs, with a zero halo, go to a stack buffer in FP32, and every
    // output vector runs the interior kernels there (u = iw + pl; the last vector's lanes past the
    // plane read the halo and are not stored).
    const int64_t vend = (d.ow + VW - 1) / VW * VW;
    const int64_t wp = (vend * S + K + S + VW - 1) / VW * VW, nr = (oh1 - oh0 - 1) * S + K;
    if (fast && d.ow <= kDwNarrowMax && nr * wp <= kDwBufFloats) {
      alignas(64) float buf[kDwBufFloats];
      const int64_t ih0 = oh0 * S - d.pt;
      for (int64_t r = 0; r < nr; ++r) {
        float* dst = buf + r * wp;
        const int64_t ih = ih0 + r;
        const bool in = ih >= 0 && ih < d.h;
        for (int64_t u = 0; u < wp; u += VW) V::store(dst + u, in ? load_row_padded(xc + ih * d.w, u - d.pl, d.w) : V::zero());
      }
      for (int64_t oh = oh0; oh < oh1; ++oh) {
        const float* rows[K];
        for (int kh = 0; kh < K; ++kh) rows[kh] = buf + ((oh - oh0) * S + kh) * wp;
        int64_t ow = 0;
        for (; ow + DWV * VW <= vend; ow += DWV * VW) {
          R acc[DWV];
          dw_interior<K, S, DWV, float>(rows, K, wc, 0, bv, ow * S, acc);
          for (int j = 0; j < DWV; ++j) emit(acc[j], oh, ow + j * VW);
        }
        if (ow < d.ow) {  // the last 1-3 vectors in one call
          const int nv = int((vend - ow) / VW);
          R acc[DWV];
          if (nv == 3) dw_interior<K, S, 3, float>(rows, K, wc, 0, bv, ow * S, acc);
          else if (nv == 2) dw_interior<K, S, 2, float>(rows, K, wc, 0, bv, ow * S, acc);
          else dw_interior<K, S, 1, float>(rows, K, wc, 0, bv, ow * S, acc);
          for (int j = 0; j < nv; ++j) emit(acc[j], oh, ow + j * VW);
        }
        row_done(oh);
      }
      if (psum) *psum = float(pooled);
      return;
    }
  }
  auto border = [&](int64_t oh, int64_t ow) {
    if constexpr (K > 0) {
      if (fast) return dw_vec_masked<K, S, TX>(d, xc, wc, bv, oh, ow);
    }
    return dw_vec_generic<TX>(d, xc, wc, bv, oh, ow);
  };
  for (int64_t oh = oh0; oh < oh1; ++oh) {
    int64_t ow = 0;
    for (; ow < std::min(lo, d.ow); ow += VW) emit(border(oh, ow), oh, ow);
    if (fast && ow < hi) {
      const TX* rows[16];
      int kh0 = -1, nrows = 0;
      for (int kh = 0; kh < K; ++kh) {
        const int64_t ih = oh * d.sh - d.pt + kh;
        if (ih < 0 || ih >= d.h) continue;
        if (kh0 < 0) kh0 = kh;
        rows[nrows++] = xc + ih * d.w;
      }
      for (; ow + DWV * VW <= hi + VW - 1 && nrows > 0; ow += DWV * VW) {
        R acc[DWV];
        dw_interior<K, S, DWV, TX>(rows, nrows, wc, kh0, bv, ow * S - d.pl, acc);
        for (int j = 0; j < DWV; ++j) emit(acc[j], oh, ow + j * VW);
      }
      for (; ow < hi && nrows > 0; ow += VW) {
        R acc[DWV];
        dw_interior<K, S, 1, TX>(rows, nrows, wc, kh0, bv, ow * S - d.pl, acc);
        emit(acc[0], oh, ow);
      }
      if (nrows == 0)
        for (; ow < hi; ow += VW) emit(bv, oh, ow);
    }
    for (; ow < d.ow; ow += VW) emit(border(oh, ow), oh, ow);
    row_done(oh);
  }
  if (psum) *psum = float(pooled);
}

template <typename TX, typename TY>
void conv_dw_t(const ConvDesc& d, const float* wt, const float* bias, const ConvArgs& args, const Exec& ex) {
  const int T = ex.pool->threads();
  const int64_t planes = d.n * d.cout;
  const int64_t rb = dw_rows_per_item(d, T), row_blocks = dw_row_blocks(d, T);
  const Epi epi{&args, d.has_res, d.has_blend};
  using PlaneFn = void (*)(const ConvDesc&, const ConvArgs&, const Epi&, const float*, const float*, int64_t, int64_t, int64_t, int64_t,
                           float*);
  PlaneFn fn = dw_plane<0, 1, TX, TY>;
  if (d.kh == d.kw && (d.sw == 1 || d.sw == 2) && d.sh == d.sw) {
    const bool s1 = d.sw == 1;
    if (d.kw == 3) fn = s1 ? dw_plane<3, 1, TX, TY> : dw_plane<3, 2, TX, TY>;
    else if (d.kw == 5) fn = s1 ? dw_plane<5, 1, TX, TY> : dw_plane<5, 2, TX, TY>;
    else if (d.kw == 7) fn = s1 ? dw_plane<7, 1, TX, TY> : dw_plane<7, 2, TX, TY>;
  }
  ex.pool->parallel_for(planes * row_blocks, [&](int64_t b, int64_t e, int) {
    for (int64_t it = b; it < e; ++it) {
      const int64_t pl = it / row_blocks, rbi = it % row_blocks;
      fn(d, args, epi, wt, bias, pl / d.cout, pl % d.cout, rbi * rb, std::min(d.oh, (rbi + 1) * rb), args.pool ? args.pool + it : nullptr);
    }
  }, planes * d.oh * d.ow * d.kh * d.kw);
}

void conv_dw(const ConvDesc& d, const float* w, const float* b, const ConvArgs& a, const Exec& ex) {
  const bool xh = a.x.dt == DType::F16, yh = a.y.dt == DType::F16;
  if (!xh && !yh) conv_dw_t<float, float>(d, w, b, a, ex);
  else if (!xh && yh) conv_dw_t<float, half_t>(d, w, b, a, ex);
  else if (xh && !yh) conv_dw_t<half_t, float>(d, w, b, a, ex);
  else conv_dw_t<half_t, half_t>(d, w, b, a, ex);
}

}  // namespace
