// The CPU kernels, written once over the SIMD layer (simd.h) and compiled once per ISA level by
// kernels_<isa>.cpp. Internal linkage throughout; the only export is that unit's KernelTable.
#pragma once

#include <algorithm>
#include <cmath>

#include "simd.h"
#include "vilrt/cpu/kernels.h"

namespace {

using namespace vilrt::cpu;
using vilrt::plan::Activation;
using vilrt::plan::DType;
using R = V::R;
using M = V::M;
constexpr int VW = V::W;

// ------------------------------------------------------------------ element access

inline R ld(DType dt, const void* p, int64_t off) {
  return dt == DType::F32 ? V::load(static_cast<const float*>(p) + off) : V::load(static_cast<const half_t*>(p) + off);
}
inline R ld(DType dt, M m, const void* p, int64_t off) {
  return dt == DType::F32 ? V::load(m, static_cast<const float*>(p) + off) : V::load(m, static_cast<const half_t*>(p) + off);
}
inline void st(DType dt, void* p, int64_t off, R v) {
  if (dt == DType::F32) V::store(static_cast<float*>(p) + off, v);
  else V::store(static_cast<half_t*>(p) + off, v);
}
inline void st(DType dt, M m, void* p, int64_t off, R v) {
  if (dt == DType::F32) V::store(m, static_cast<float*>(p) + off, v);
  else V::store(m, static_cast<half_t*>(p) + off, v);
}
inline float ld1(DType dt, const void* p, int64_t off) {
  return dt == DType::F32 ? static_cast<const float*>(p)[off] : h2f(static_cast<const half_t*>(p)[off]);
}
inline void st1(DType dt, void* p, int64_t off, float v) {
  if (dt == DType::F32) static_cast<float*>(p)[off] = v;
  else static_cast<half_t*>(p)[off] = f2h(v);
}
inline float ldt(const float* p) { return *p; }
inline float ldt(const half_t* p) { return h2f(*p); }

// ------------------------------------------------------------------ activations

inline R act_apply(R v, const Act& a) {
  switch (a.kind) {
    case Activation::None: return v;
    case Activation::Relu: return V::max(v, V::zero());
    case Activation::HardSwish:
      return V::mul(v, V::min(V::max(V::fma(v, V::set1(1.f / 6.f), V::set1(0.5f)), V::zero()), V::set1(1.f)));
    case Activation::HardSigmoid:
      return V::min(V::max(V::fma(v, V::set1(a.alpha), V::set1(a.beta)), V::zero()), V::set1(1.f));
    case Activation::Sigmoid: return vsigmoid(v);
    case Activation::Gelu:
      return V::mul(V::mul(V::set1(0.5f), v), V::add(V::set1(1.f), verf(V::mul(v, V::set1(0.70710678118654752f)))));
    case Activation::GeluTanh: {
      const R u = V::mul(V::set1(0.7978845608028654f), V::fma(V::mul(V::set1(0.044715f), v), V::mul(v, v), v));
      return V::mul(V::mul(V::set1(0.5f), v), V::add(V::set1(1.f), vtanh(u)));
    }
  }
  return v;
}
inline float act1(float x, const Act& a) {
  alignas(64) float t[VW];
  for (int i = 0; i < VW; ++i) t[i] = x;
  const R r = act_apply(V::load(t), a);
  V::store(t, r);
  return t[0];
}

// Epilogue of conv kernels at element offset `off` of the output planes (same for res / blend).
struct Epi {
  const ConvArgs* a;
  bool res, blend;
  inline R apply(R v, int64_t off_y, int64_t off_r, int64_t off_a, int64_t off_b, M m, bool full) const {
    if (blend) {
      const R ga = full ? ld(a->blend_a.dt, a->blend_a.p, off_a) : ld(a->blend_a.dt, m, a->blend_a.p, off_a);
      const R gb = full ? ld(a->blend_b.dt, a->blend_b.p, off_b) : ld(a->blend_b.dt, m, a->blend_b.p, off_b);
      v = V::fma(v, V::sub(ga, gb), gb);
    }
    if (res) v = V::add(v, full ? ld(a->res.dt, a->res.p, off_r) : ld(a->res.dt, m, a->res.p, off_r));
    (void)off_y;
    return v;
  }
};

// ------------------------------------------------------------------ GEMM convolution

// Register tile MR x NT: AVX-512 8 x 48 and NEON 8 x 12 (24 accumulators of 32 vector registers),
// AVX2 4 x 24 (12 of 16).
#if defined(VILRT_CPU_ISA_NEON)
constexpr int MR = 8;
#else
constexpr int MR = VW == 16 ? 8 : 4;
#endif
constexpr int NV = 3;
constexpr int NT = NV * VW;

template <bool MASK, typename TB>
inline void ukernel(const float* __restrict a, const TB* __restrict b, int64_t ldb, int64_t K, int np, R (&acc)[MR][NV]) {
  for (int r = 0; r < MR; ++r)
    for (int j = 0; j < NV; ++j) acc[r][j] = V::zero();
  M m[NV];
  if constexpr (MASK)
    for (int j = 0; j < NV; ++j) m[j] = V::first(np - j * VW);
  for (int64_t k = 0; k < K; ++k) {
    R bv[NV];
    for (int j = 0; j < NV; ++j) bv[j] = MASK ? V::load(m[j], b + j * VW) : V::load(b + j * VW);
    for (int r = 0; r < MR; ++r) {
      const R ar = V::set1(a[r]);
      for (int j = 0; j < NV; ++j) acc[r][j] = V::fma(ar, bv[j], acc[r][j]);
    }
    a += MR;
    b += ldb;
  }
}

// Stride-1 conv on one output-row tile straight from the input rows (no im2col): for every
// (c, kh, kw) the B vectors are the input row shifted by kw; border columns masked, rows outside
// the image skipped.
template <bool MASK, typename TX>
inline void ukernel_row(const float* __restrict a, const TX* __restrict x, int64_t sc, const ConvDesc& d, int64_t oh, int64_t ow0, int np,
                        int64_t cin_g, R (&acc)[MR][NV]) {
  for (int r = 0; r < MR; ++r)
    for (int j = 0; j < NV; ++j) acc[r][j] = V::zero();
  M mk[8][NV];
  if constexpr (MASK)
    for (int kw = 0; kw < d.kw; ++kw)
      for (int j = 0; j < NV; ++j) {
        const int64_t c0 = ow0 + j * VW - d.pl + int64_t(kw) * d.dw;  // input column of lane 0
        const int lo = int(std::clamp<int64_t>(-c0, 0, VW));
        const int hi = int(std::clamp<int64_t>(d.w - c0, 0, std::clamp<int64_t>(np - j * VW, 0, VW)));
        mk[kw][j] = V::range(lo, std::max(lo, hi));
      }
  for (int64_t c = 0; c < cin_g; ++c) {
    const TX* xc = x + c * sc;
    for (int kh = 0; kh < d.kh; ++kh) {
      const int64_t ih = oh - d.pt + int64_t(kh) * d.dh;
      if (ih < 0 || ih >= d.h) {
        a += d.kw * MR;
        continue;
      }
      const TX* row = xc + ih * d.w + ow0 - d.pl;
      for (int kw = 0; kw < d.kw; ++kw) {
        const TX* b = row + kw * d.dw;
        R bv[NV];
        for (int j = 0; j < NV; ++j) bv[j] = MASK ? V::load(mk[kw][j], b + j * VW) : V::load(b + j * VW);
        for (int r = 0; r < MR; ++r) {
          const R ar = V::set1(a[r]);
          for (int j = 0; j < NV; ++j) acc[r][j] = V::fma(ar, bv[j], acc[r][j]);
        }
        a += MR;
      }
    }
  }
}

// im2col of one tile of output pixels [p0, p0 + np) into panel[K][NT] (zero padded).
template <typename TX>
void pack_tile(float* __restrict panel, const ConvDesc& d, const TX* __restrict x, int64_t sc, int64_t p0, int np) {
  struct Seg { int64_t oh, ow0; int len, off; };
  Seg segs[NT];
  int ns = 0;
  for (int off = 0; off < np;) {
    const int64_t p = p0 + off, oh = p / d.ow, ow0 = p % d.ow;
    const int len = int(std::min<int64_t>(np - off, d.ow - ow0));
    segs[ns++] = {oh, ow0, len, off};
    off += len;
  }
  const int64_t cin_g = d.cin / d.groups;
  float* dst = panel;
  for (int64_t c = 0; c < cin_g; ++c)
    for (int kh = 0; kh < d.kh; ++kh)
      for (int kw = 0; kw < d.kw; ++kw, dst += NT) {
        for (int s = 0; s < ns; ++s) {
          const Seg& g = segs[s];
          float* o = dst + g.off;
          const int64_t ih = g.oh * d.sh - d.pt + int64_t(kh) * d.dh;
          if (ih < 0 || ih >= d.h) {
            for (int i = 0; i < g.len; ++i) o[i] = 0.f;
            continue;
          }
          const TX* row = x + c * sc + ih * d.w;
          const int64_t iw0 = g.ow0 * d.sw - d.pl + int64_t(kw) * d.dw;
          if (d.sw == 1) {
            const int lo = int(std::clamp<int64_t>(-iw0, 0, g.len)), hi = int(std::clamp<int64_t>(d.w - iw0, lo, g.len));
            for (int i = 0; i < lo; ++i) o[i] = 0.f;
            int i = lo;
            for (; i + VW <= hi; i += VW) V::store(o + i, V::load(row + iw0 + i));
            for (; i < hi; ++i) o[i] = ldt(row + iw0 + i);
            for (i = hi; i < g.len; ++i) o[i] = 0.f;
          } else if (d.sw == 2) {  // even lanes of pairs: masked loads + permute
            const int lo = int(std::clamp<int64_t>((-iw0 + 1) / 2, 0, g.len));
            const int hi = int(std::clamp<int64_t>(iw0 >= d.w ? 0 : (d.w - 1 - iw0) / 2 + 1, lo, g.len));
            for (int i = 0; i < lo; ++i) o[i] = 0.f;
            int i = lo;
            for (; i + VW <= hi; i += VW) V::store(o + i, V::load_s2(V::first(VW), row + iw0 + 2 * i));
            for (; i < hi; ++i) o[i] = ldt(row + iw0 + 2 * i);
            for (i = hi; i < g.len; ++i) o[i] = 0.f;
          } else {
            for (int i = 0; i < g.len; ++i) {
              const int64_t iw = iw0 + int64_t(i) * d.sw;
              o[i] = (iw >= 0 && iw < d.w) ? ldt(row + iw) : 0.f;
            }
          }
        }
        for (int i = np; i < NT; ++i) dst[i] = 0.f;
      }
}

template <typename TX, typename TY>
void conv_gemm_t(const ConvDesc& d, const PackedConv& pk, const ConvArgs& args, const Exec& ex) {
  const int64_t P = d.oh * d.ow, tiles = (P + NT - 1) / NT, G = d.groups, cb = pk.cblocks, K = pk.k;
  const int64_t cin_g = d.cin / G, cout_g = d.cout / G;
  const bool direct = d.kh == 1 && d.kw == 1 && d.sh == 1 && d.sw == 1 && d.pt == 0 && d.pl == 0 &&
                      d.oh == d.h && d.ow == d.w;
  const int T = ex.pool->threads();
  // Row mode: stride-1 convs over wide rows read the input rows directly (tiles never span rows).
  const bool rowmode = !direct && d.sh == 1 && d.sw == 1 && d.kw <= 8 && d.ow >= 2 * NT;
  const int64_t row_tiles = (d.ow + NT - 1) / NT;
  const int64_t ntiles = rowmode ? d.oh * row_tiles : tiles;
  const int64_t base_items = d.n * G * ntiles;
  int64_t chunks = 1;
  if (base_items < 8 * T) chunks = std::min<int64_t>(cb, (8 * T + base_items - 1) / base_items);
  const int64_t per_chunk = (cb + chunks - 1) / chunks;
  chunks = (cb + per_chunk - 1) / per_chunk;
  const Epi epi{&args, d.has_res, d.has_blend};
  const TX* x = static_cast<const TX*>(args.x.p);
  TY* y = static_cast<TY*>(args.y.p);
  ex.pool->parallel_for(base_items * chunks, [&](int64_t b, int64_t e, int tid) {
    float* panel = ex.scratch[tid];
    int64_t packed_key = -1;
    for (int64_t it = b; it < e; ++it) {
      const int64_t ch = it % chunks, key = it / chunks;
      const int64_t t = key % ntiles, g = (key / ntiles) % G, n = key / (ntiles * G);
      const int64_t orow = rowmode ? t / row_tiles : 0, ow0 = rowmode ? (t % row_tiles) * NT : 0;
      const int64_t p0 = rowmode ? orow * d.ow + ow0 : t * NT;
      const int np = int(rowmode ? std::min<int64_t>(NT, d.ow - ow0) : std::min<int64_t>(NT, P - p0));
      const TX* xg = x + n * args.x.sn + g * cin_g * args.x.sc;
      const bool interior = rowmode && np == NT && ow0 - d.pl >= 0 && ow0 + NT - 1 - d.pl + int64_t(d.kw - 1) * d.dw <= d.w - 1;
      const float* bptr = nullptr;
      const TX* bx = nullptr;
      int64_t ldb = 0;
      if (rowmode) {
      } else if (direct) {
        bx = xg + p0;
        ldb = args.x.sc;
      } else {
        if (key != packed_key) {
          pack_tile<TX>(panel, d, xg, args.x.sc, p0, np);
          packed_key = key;
        }
        bptr = panel;
        ldb = NT;
      }
      const int64_t cb0 = ch * per_chunk, cb1 = std::min(cb, cb0 + per_chunk);
      for (int64_t c = cb0; c < cb1; ++c) {
        R acc[MR][NV];
        const float* a = pk.a + (g * cb + c) * K * MR;
        if (rowmode) {
          if (interior) ukernel_row<false, TX>(a, xg, args.x.sc, d, orow, ow0, np, cin_g, acc);
          else ukernel_row<true, TX>(a, xg, args.x.sc, d, orow, ow0, np, cin_g, acc);
        } else if (direct) {
          if (np < NT) ukernel<true>(a, bx, ldb, K, np, acc);
          else ukernel<false>(a, bx, ldb, K, np, acc);
        } else {
          ukernel<false>(a, bptr, ldb, K, np, acc);
        }
        const float* bias = pk.bias + (g * cb + c) * MR;
        for (int r = 0; r < MR; ++r) {
          const int64_t co = c * MR + r;
          if (co >= cout_g) break;
          const int64_t coa = g * cout_g + co;
          const R bv = V::set1(bias[r]);
          const int64_t oy = n * args.y.sn + coa * args.y.sc + p0;
          const int64_t orr = n * args.res.sn + coa * args.res.sc + p0;
          const int64_t oa = n * args.blend_a.sn + coa * args.blend_a.sc + p0;
          const int64_t ob = n * args.blend_b.sn + coa * args.blend_b.sc + p0;
          for (int j = 0; j < NV; ++j) {
            const int lanes = np - j * VW;
            if (lanes <= 0) break;
            const bool full = lanes >= VW;
            const M m = V::first(lanes);
            R v = act_apply(V::add(acc[r][j], bv), d.act);
            v = epi.apply(v, oy + j * VW, orr + j * VW, oa + j * VW, ob + j * VW, m, full);
            if (full) V::store(y + oy + j * VW, v);
            else V::store(m, y + oy + j * VW, v);
          }
        }
      }
    }
  });
}

void conv_gemm(const ConvDesc& d, const PackedConv& pk, const ConvArgs& a, const Exec& ex) {
  const bool xh = a.x.dt == DType::F16, yh = a.y.dt == DType::F16;
  if (!xh && !yh) conv_gemm_t<float, float>(d, pk, a, ex);
  else if (!xh && yh) conv_gemm_t<float, half_t>(d, pk, a, ex);
  else if (xh && !yh) conv_gemm_t<half_t, float>(d, pk, a, ex);
  else conv_gemm_t<half_t, half_t>(d, pk, a, ex);
}

// ------------------------------------------------------------------ depthwise convolution

constexpr int DWV = 4;  // vectors per output row chunk (independent accumulators)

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
  else return V::load_s2(V::first(VW), p);
}

// Interior of a row: 4 vectors, compile-time kernel size and stride, all taps in bounds.
template <int K, int S, typename TX>
inline void dw_interior4(const TX* const* rows, int nrows, const float* wc, int kh0, R bias, int64_t iw0, R (&acc)[DWV]) {
  for (int j = 0; j < DWV; ++j) acc[j] = bias;
  for (int r = 0; r < nrows; ++r) {
    const TX* row = rows[r] + iw0;
    const float* w = wc + (kh0 + r) * K;
    for (int kw = 0; kw < K; ++kw) {
      const R wv = V::set1(w[kw]);
      for (int j = 0; j < DWV; ++j) acc[j] = V::fma(wv, load_s<S>(row + j * VW * S + kw), acc[j]);
    }
  }
}
template <int K, int S, typename TX>
inline R dw_interior1(const TX* const* rows, int nrows, const float* wc, int kh0, R bias, int64_t iw0) {
  R acc = bias;
  for (int r = 0; r < nrows; ++r) {
    const TX* row = rows[r] + iw0;
    const float* w = wc + (kh0 + r) * K;
    for (int kw = 0; kw < K; ++kw) acc = V::fma(V::set1(w[kw]), load_s<S>(row + kw), acc);
  }
  return acc;
}

template <int K, int S, typename TX, typename TY>
void dw_plane(const ConvDesc& d, const ConvArgs& args, const Epi& epi, const float* wt, const float* bias, int64_t n, int64_t c, int64_t oh0,
              int64_t oh1) {
  const TX* xc = static_cast<const TX*>(args.x.p) + n * args.x.sn + c * args.x.sc;
  TY* yc = static_cast<TY*>(args.y.p) + n * args.y.sn + c * args.y.sc;
  const float* wc = wt + c * d.kh * d.kw;
  const R bv = V::set1(bias[c]);
  const int64_t ro = n * args.res.sn + c * args.res.sc, ao = n * args.blend_a.sn + c * args.blend_a.sc,
                bo = n * args.blend_b.sn + c * args.blend_b.sc;
  auto emit = [&](R v, int64_t pix, int lanes) {
    const bool full = lanes >= VW;
    const M m = V::first(lanes);
    v = epi.apply(act_apply(v, d.act), 0, ro + pix, ao + pix, bo + pix, m, full);
    if (full) V::store(yc + pix, v);
    else V::store(m, yc + pix, v);
  };
  const bool fast = K > 0 && d.dw == 1 && d.dh == 1;
  // interior vector starts: ow*S - pl >= 0 and (ow + VW - 1)*S - pl + K - 1 <= w - 1
  int64_t lo = fast ? (d.pl + S - 1) / S : d.ow, hi = lo;
  if (fast) {
    const int64_t last = (d.w - K + d.pl) / S - (VW - 1);  // largest interior vector start
    hi = std::min<int64_t>(d.ow - VW + 1, last + 1);
    if (hi < lo) hi = lo;
  }
  auto border = [&](int64_t oh, int64_t ow) {
    if constexpr (K > 0) {
      if (fast) return dw_vec_masked<K, S, TX>(d, xc, wc, bv, oh, ow);
    }
    return dw_vec_generic<TX>(d, xc, wc, bv, oh, ow);
  };
  for (int64_t oh = oh0; oh < oh1; ++oh) {
    int64_t ow = 0;
    for (; ow < std::min(lo, d.ow); ow += VW) emit(border(oh, ow), oh * d.ow + ow, int(std::min<int64_t>(VW, d.ow - ow)));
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
        dw_interior4<K, S, TX>(rows, nrows, wc, kh0, bv, ow * S - d.pl, acc);
        for (int j = 0; j < DWV; ++j) emit(acc[j], oh * d.ow + ow + j * VW, VW);
      }
      for (; ow < hi && nrows > 0; ow += VW) emit(dw_interior1<K, S, TX>(rows, nrows, wc, kh0, bv, ow * S - d.pl), oh * d.ow + ow, VW);
      if (nrows == 0)
        for (; ow < hi; ow += VW) emit(bv, oh * d.ow + ow, VW);
    }
    for (; ow < d.ow; ow += VW) emit(border(oh, ow), oh * d.ow + ow, int(std::min<int64_t>(VW, d.ow - ow)));
  }
}

template <typename TX, typename TY>
void conv_dw_t(const ConvDesc& d, const float* wt, const float* bias, const ConvArgs& args, const Exec& ex) {
  const int T = ex.pool->threads();
  const int64_t planes = d.n * d.cout;
  int64_t rb = d.oh;  // output rows per work item
  if (planes < 8 * T) rb = std::max<int64_t>(1, d.oh * planes / (8 * T));
  const int64_t row_blocks = (d.oh + rb - 1) / rb;
  const Epi epi{&args, d.has_res, d.has_blend};
  using PlaneFn = void (*)(const ConvDesc&, const ConvArgs&, const Epi&, const float*, const float*, int64_t, int64_t, int64_t, int64_t);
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
      fn(d, args, epi, wt, bias, pl / d.cout, pl % d.cout, rbi * rb, std::min(d.oh, (rbi + 1) * rb));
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

// ------------------------------------------------------------------ fused pointwise -> depthwise
// The 1x1 expand conv's output for a band of rows and a group of channel blocks goes to per-thread
// scratch (FP32, L2-sized) and the depthwise conv reads it from there: the expanded tensor never
// touches memory. Bands overlap by the depthwise halo (recomputed).
template <typename TX, typename TY>
void pw_dw_t(const ConvDesc& pw, const PackedConv& pk, const ConvDesc& dw, const float* dww, const float* dwb, const ConvArgs& pa,
             const ConvArgs& da, const Exec& ex) {
  const int64_t W = pw.w, H = pw.h, P = H * W, cb = pk.cblocks, C = pw.cout;
  const int K = dw.kh, S = dw.sh;
  const int64_t RB = S == 1 ? 4 : 2;                          // output rows per band
  const int64_t rows_max = (RB - 1) * S + K;
  const int64_t budget = 384 * 1024 / 4;                        // floats of scratch per thread
  const int64_t G = std::clamp<int64_t>(budget / (MR * rows_max * W), 1, cb);
  const int64_t groups = (cb + G - 1) / G, bands = (dw.oh + RB - 1) / RB;
  using PlaneFn = void (*)(const ConvDesc&, const ConvArgs&, const Epi&, const float*, const float*, int64_t, int64_t, int64_t, int64_t);
  PlaneFn fn = dw_plane<0, 1, float, TY>;
  if (dw.kh == dw.kw && (dw.sw == 1 || dw.sw == 2) && dw.sh == dw.sw) {
    const bool s1 = dw.sw == 1;
    if (dw.kw == 3) fn = s1 ? dw_plane<3, 1, float, TY> : dw_plane<3, 2, float, TY>;
    else if (dw.kw == 5) fn = s1 ? dw_plane<5, 1, float, TY> : dw_plane<5, 2, float, TY>;
    else if (dw.kw == 7) fn = s1 ? dw_plane<7, 1, float, TY> : dw_plane<7, 2, float, TY>;
  }
  const Epi depi{&da, dw.has_res, dw.has_blend};
  const TX* x = static_cast<const TX*>(pa.x.p);
  ex.pool->parallel_for(pw.n * groups * bands, [&](int64_t b, int64_t e, int tid) {
    float* scr = ex.scratch[tid];
    for (int64_t it = b; it < e; ++it) {
      const int64_t band = it % bands, grp = (it / bands) % groups, n = it / (bands * groups);
      const int64_t oh0 = band * RB, oh1 = std::min(dw.oh, oh0 + RB);
      const int64_t ih0 = std::max<int64_t>(0, oh0 * S - dw.pt), ih1 = std::min<int64_t>(H, (oh1 - 1) * S - dw.pt + K);
      const int64_t rows = ih1 - ih0, plane = rows * W;
      const int64_t c0 = grp * G, c1 = std::min(cb, c0 + G);
      const TX* xn = x + n * pa.x.sn;
      // (a) expand rows [ih0, ih1) of channel blocks [c0, c1) into scratch [(c - c0)*MR + r][rows][W]
      for (int64_t p0 = ih0 * W; p0 < ih1 * W; p0 += NT) {
        const int np = int(std::min<int64_t>(NT, ih1 * W - p0));
        for (int64_t c = c0; c < c1; ++c) {
          R acc[MR][NV];
          const float* a = pk.a + c * pk.k * MR;
          if (np < NT) ukernel<true>(a, xn + p0, pa.x.sc, pk.k, np, acc);
          else ukernel<false>(a, xn + p0, pa.x.sc, pk.k, np, acc);
          const float* bias = pk.bias + c * MR;
          for (int r = 0; r < MR; ++r) {
            if (c * MR + r >= C) break;
            float* o = scr + ((c - c0) * MR + r) * plane + (p0 - ih0 * W);
            const R bv = V::set1(bias[r]);
            for (int j = 0; j < NV; ++j) {
              const int lanes = np - j * VW;
              if (lanes <= 0) break;
              const R v = act_apply(V::add(acc[r][j], bv), pw.act);
              if (lanes >= VW) V::store(o + j * VW, v);
              else V::store(V::first(lanes), o + j * VW, v);
            }
          }
        }
      }
      // (b) depthwise over the band, reading the scratch planes (row ih at (ih - ih0) * W)
      ConvArgs a2 = da;
      const int64_t cfirst = c0 * MR;
      a2.x = Planes{nullptr, DType::F32, 0, plane};
      a2.x.p = reinterpret_cast<void*>(reinterpret_cast<uintptr_t>(scr) - uintptr_t((ih0 * W + cfirst * plane) * int64_t(sizeof(float))));
      for (int64_t c = cfirst; c < std::min(C, c1 * MR); ++c) fn(dw, a2, depi, dww, dwb, n, c, oh0, oh1);
    }
  }, pw.n * P * pk.k * C);
}

void pw_dw(const ConvDesc& pw, const PackedConv& pk, const ConvDesc& dw, const float* dww, const float* dwb, const ConvArgs& pa,
           const ConvArgs& da, const Exec& ex) {
  const bool xh = pa.x.dt == DType::F16, yh = da.y.dt == DType::F16;
  if (!xh && !yh) pw_dw_t<float, float>(pw, pk, dw, dww, dwb, pa, da, ex);
  else if (!xh && yh) pw_dw_t<float, half_t>(pw, pk, dw, dww, dwb, pa, da, ex);
  else if (xh && !yh) pw_dw_t<half_t, float>(pw, pk, dw, dww, dwb, pa, da, ex);
  else pw_dw_t<half_t, half_t>(pw, pk, dw, dww, dwb, pa, da, ex);
}

// ------------------------------------------------------------------ strided element-wise

struct RowSplit {
  int64_t rows, len, chunk, chunks;
};
inline RowSplit split_rows(const int64_t* dims, int threads) {
  RowSplit s;
  s.rows = dims[0] * dims[1] * dims[2] * dims[3] * dims[4];
  s.len = dims[5];
  s.chunk = s.len;
  if (s.rows < 4 * threads && s.len > 4096) s.chunk = std::max<int64_t>(1024, (s.len + 4 * threads - 1) / (4 * threads) / VW * VW);
  s.chunks = (s.len + s.chunk - 1) / s.chunk;
  return s;
}
inline int64_t row_offset(const Strided& t, const int64_t* dims, int64_t row) {
  int64_t off = 0;
  for (int d = 4; d >= 0; --d) {
    off += (row % dims[d]) * t.st[d];
    row /= dims[d];
  }
  return off;
}

// Loads a vector of `lanes` elements starting at element index i of a strided row.
inline R row_load(const Strided& t, int64_t base, int64_t i, int lanes) {
  const int64_t s = t.st[5];
  if (s == 1) return lanes >= VW ? ld(t.dt, t.p, base + i) : ld(t.dt, V::first(lanes), t.p, base + i);
  if (s == 0) return V::set1(ld1(t.dt, t.p, base));
  alignas(64) float tmp[VW];
  for (int l = 0; l < VW; ++l) tmp[l] = l < lanes ? ld1(t.dt, t.p, base + (i + l) * s) : 0.f;
  return V::load(tmp);
}
inline void row_store(const Strided& t, int64_t base, int64_t i, int lanes, R v) {
  const int64_t s = t.st[5];
  if (s == 1) {
    if (lanes >= VW) st(t.dt, t.p, base + i, v);
    else st(t.dt, V::first(lanes), t.p, base + i, v);
    return;
  }
  alignas(64) float tmp[VW];
  V::store(tmp, v);
  for (int l = 0; l < lanes; ++l) st1(t.dt, t.p, base + (i + l) * s, tmp[l]);
}

template <typename F>
void for_rows(const int64_t* dims, const Exec& ex, F f) {
  const RowSplit s = split_rows(dims, ex.pool->threads());
  ex.pool->parallel_for(s.rows * s.chunks, [&](int64_t b, int64_t e, int) {
    for (int64_t it = b; it < e; ++it) {
      const int64_t row = it / s.chunks, c = it % s.chunks;
      const int64_t i0 = c * s.chunk, i1 = std::min(s.len, i0 + s.chunk);
      f(row, i0, i1);
    }
  }, s.rows * s.len);
}

inline R unary_apply(UnaryOp op, const Act& a, R v) {
  switch (op) {
    case UnaryOp::Relu: return V::max(v, V::zero());
    case UnaryOp::HardSwish: return act_apply(v, {Activation::HardSwish, 0, 0});
    case UnaryOp::HardSigmoid: return act_apply(v, {Activation::HardSigmoid, a.alpha, a.beta});
    case UnaryOp::Sigmoid: return vsigmoid(v);
    case UnaryOp::Gelu: return act_apply(v, {Activation::Gelu, 0, 0});
    case UnaryOp::GeluTanh: return act_apply(v, {Activation::GeluTanh, 0, 0});
    case UnaryOp::Erf: return verf(v);
    case UnaryOp::Sqrt: return V::sqrt(v);
  }
  return v;
}

void unary(UnaryOp op, const Act& a, const Strided& x, const Strided& y, const int64_t* dims, const Exec& ex) {
  for_rows(dims, ex, [&](int64_t row, int64_t i0, int64_t i1) {
    const int64_t bx = row_offset(x, dims, row), by = row_offset(y, dims, row);
    for (int64_t i = i0; i < i1; i += VW) {
      const int lanes = int(std::min<int64_t>(VW, i1 - i));
      row_store(y, by, i, lanes, unary_apply(op, a, row_load(x, bx, i, lanes)));
    }
  });
}

void binary(BinaryOp op, const Strided& a, const Strided& b, const Strided& y, const int64_t* dims, const Exec& ex) {
  for_rows(dims, ex, [&](int64_t row, int64_t i0, int64_t i1) {
    const int64_t ba = row_offset(a, dims, row), bb = row_offset(b, dims, row), by = row_offset(y, dims, row);
    for (int64_t i = i0; i < i1; i += VW) {
      const int lanes = int(std::min<int64_t>(VW, i1 - i));
      const R va = row_load(a, ba, i, lanes), vb = row_load(b, bb, i, lanes);
      R r;
      switch (op) {
        case BinaryOp::Add: r = V::add(va, vb); break;
        case BinaryOp::Sub: r = V::sub(va, vb); break;
        case BinaryOp::Mul: r = V::mul(va, vb); break;
        case BinaryOp::Div: r = V::div(va, vb); break;
        default: {
          alignas(64) float ta[VW], tb[VW];
          V::store(ta, va);
          V::store(tb, vb);
          for (int l = 0; l < VW; ++l) ta[l] = float(std::pow(double(ta[l]), double(tb[l])));
          r = V::load(ta);
        }
      }
      row_store(y, by, i, lanes, r);
    }
  });
}

void gate_blend(const Strided& g, const Strided& a, const Strided& b, const Strided& y, const int64_t* dims, const Exec& ex) {
  for_rows(dims, ex, [&](int64_t row, int64_t i0, int64_t i1) {
    const int64_t bg = row_offset(g, dims, row), ba = row_offset(a, dims, row), bb = row_offset(b, dims, row),
                  by = row_offset(y, dims, row);
    for (int64_t i = i0; i < i1; i += VW) {
      const int lanes = int(std::min<int64_t>(VW, i1 - i));
      const R vg = row_load(g, bg, i, lanes), va = row_load(a, ba, i, lanes), vb = row_load(b, bb, i, lanes);
      row_store(y, by, i, lanes, V::fma(vg, V::sub(va, vb), vb));
    }
  });
}

void copy(const Strided& x, const Strided& y, const int64_t* dims, const Exec& ex) {
  for_rows(dims, ex, [&](int64_t row, int64_t i0, int64_t i1) {
    const int64_t bx = row_offset(x, dims, row), by = row_offset(y, dims, row);
    if (x.st[5] == 1 && y.st[5] == 1 && x.dt == y.dt) {
      const size_t es = x.dt == DType::F32 ? 4 : 2;
      std::memcpy(static_cast<uint8_t*>(y.p) + (by + i0) * int64_t(es), static_cast<const uint8_t*>(x.p) + (bx + i0) * int64_t(es),
                  size_t(i1 - i0) * es);
      return;
    }
    for (int64_t i = i0; i < i1; i += VW) {
      const int lanes = int(std::min<int64_t>(VW, i1 - i));
      row_store(y, by, i, lanes, row_load(x, bx, i, lanes));
    }
  });
}

void channel_affine(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t hw, const float* s, const float* t, const Exec& ex) {
  ex.pool->parallel_for(n * c, [&](int64_t b, int64_t e, int) {
    for (int64_t it = b; it < e; ++it) {
      const int64_t ni = it / c, ci = it % c;
      const int64_t ox = ni * x.sn + ci * x.sc, oy = ni * y.sn + ci * y.sc;
      const R vs = V::set1(s[ci]), vt = V::set1(t[ci]);
      for (int64_t i = 0; i < hw; i += VW) {
        const int lanes = int(std::min<int64_t>(VW, hw - i));
        const M m = V::first(lanes);
        st(y.dt, m, y.p, oy + i, V::fma(ld(x.dt, m, x.p, ox + i), vs, vt));
      }
    }
  }, n * c * hw);
}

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

void squeeze_excite(const Planes& x, const Planes& y, int64_t n, int64_t c, int64_t hw, int64_t s, const float* w1, const float* b1,
                    const float* w2, const float* b2, const Act& act, const Act& gate, const Exec& ex) {
  float* pooled = ex.scratch[0];          // n*c
  float* hidden = pooled + n * c;         // s
  float* scale = hidden + s;              // n*c
  pool_into(x, n, c, hw, pooled, ex);
  for (int64_t ni = 0; ni < n; ++ni) {
    for (int64_t j = 0; j < s; ++j) {
      double acc = b1[j];
      for (int64_t ci = 0; ci < c; ++ci) acc += double(w1[j * c + ci]) * pooled[ni * c + ci];
      hidden[j] = act1(float(acc), act);
    }
    for (int64_t ci = 0; ci < c; ++ci) {
      double acc = b2[ci];
      for (int64_t j = 0; j < s; ++j) acc += double(w2[ci * s + j]) * hidden[j];
      scale[ni * c + ci] = act1(float(acc), gate);
    }
  }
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
    for (int64_t mi = 0; mi < m; ++mi)
      for (int64_t p = 0; p < P; ++p) {
        double acc = b1[mi];
        for (int64_t ci = 0; ci < c; ++ci) acc += double(w1[mi * c + ci]) * pooled[ci * P + p];
        hid[mi * P + p] = act1(float(acc), act);
      }
    for (int64_t ci = 0; ci < c; ++ci)
      for (int64_t p = 0; p < P; ++p) {
        const bool is_h = p < h;
        const float* wr = (is_h ? wh : ww) + ci * m;
        double acc = is_h ? bh[ci] : bw[ci];
        for (int64_t mi = 0; mi < m; ++mi) acc += double(wr[mi]) * hid[mi * P + p];
        att[ci * P + p] = float(1.0 / (1.0 + std::exp(-double(float(acc)))));
      }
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
  float* part = score + n;       // 2*T partial max / sum
  float* qv = part + 2 * T;      // d
  const int64_t chunk = std::max<int64_t>(VW * 64, (n + T - 1) / T);
  const int64_t chunks = (n + chunk - 1) / chunk;
  for (int64_t bi = 0; bi < b; ++bi) {
    for (int64_t c = 0; c < d; ++c) qv[c] = ld1(q.dt, q.p, bi * q.st[0] + c * q.st[1]) * scale;
    for (int t = 0; t < 2 * T; ++t) part[t] = t < T ? -INFINITY : 0.f;
    ex.pool->parallel_for(chunks, [&](int64_t cb, int64_t ce, int tid) {
      float mx = -INFINITY;
      for (int64_t ch = cb; ch < ce; ++ch) {
        const int64_t p0 = ch * chunk, p1 = std::min(n, p0 + chunk);
        for (int64_t p = p0; p < p1; p += VW) {
          const int lanes = int(std::min<int64_t>(VW, p1 - p));
          const M mm = V::first(lanes);
          R acc = V::zero();
          for (int64_t c = 0; c < d; ++c) acc = V::fma(V::set1(qv[c]), ld(k.dt, mm, k.p, bi * k.sn + c * k.sc + p), acc);
          V::store(mm, score + p, acc);
          for (int l = 0; l < lanes; ++l) mx = std::max(mx, score[p + l]);
        }
      }
      part[tid] = std::max(part[tid], mx);
    }, n * d);
    float mx = -INFINITY;
    for (int t = 0; t < T; ++t) mx = std::max(mx, part[t]);
    ex.pool->parallel_for(chunks, [&](int64_t cb, int64_t ce, int tid) {
      R s = V::zero();
      const R vm = V::set1(mx);
      for (int64_t ch = cb; ch < ce; ++ch) {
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
      }
      part[T + tid] += V::sum(s);
    }, n * 8);
    double sum = 0;
    for (int t = 0; t < T; ++t) sum += part[T + t];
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

#define VILRT_KERNEL_TABLE(ISA)                                                                                       \
  {ISA,          MR,          NT,      VW,     conv_gemm,         conv_dw,         unary,  binary, gate_blend, copy, \
   channel_affine, global_avg_pool, reduce_mean3, softmax_rows, layer_norm_rows, matmul, gemm_bt, resize,           \
   squeeze_excite, eca,       coord_attention, global_query_attention, pw_dw}

#if defined(VILRT_CPU_BF16)
// ------------------------------------------------------------------ BF16 dot-product GEMM conv
// Weights as BF16 pairs [g][cblock][K/2][MR][2]; each tile's im2col panel is packed in FP32, then
// converted to BF16 pairs [K/2][NT][2]; vdpbf16ps accumulates pair products in FP32 (32 MACs per
// instruction). Same epilogue as the FP32 path.
namespace {

inline __m512i bf16_pairs(const float* r0, const float* r1) {
  const __m512i idx = _mm512_set_epi16(31, 15, 30, 14, 29, 13, 28, 12, 27, 11, 26, 10, 25, 9, 24, 8, 23, 7, 22, 6, 21, 5, 20, 4, 19, 3, 18, 2,
                                       17, 1, 16, 0);
  const __m512bh v = _mm512_cvtne2ps_pbh(_mm512_loadu_ps(r1), _mm512_loadu_ps(r0));  // low 16 = r0, high 16 = r1
  return _mm512_permutexvar_epi16(idx, (__m512i)v);
}

template <typename TX, typename TY>
void conv_gemm_bf16_t(const ConvDesc& d, const PackedConv& pk, const ConvArgs& args, const Exec& ex) {
  const int64_t P = d.oh * d.ow, tiles = (P + NT - 1) / NT, G = d.groups, cb = pk.cblocks, K = pk.k, K2 = (K + 1) / 2;
  const int64_t cin_g = d.cin / G, cout_g = d.cout / G;
  const int T = ex.pool->threads();
  const int64_t base_items = d.n * G * tiles;
  int64_t chunks = 1;
  if (base_items < 8 * T) chunks = std::min<int64_t>(cb, (8 * T + base_items - 1) / base_items);
  const int64_t per_chunk = (cb + chunks - 1) / chunks;
  chunks = (cb + per_chunk - 1) / per_chunk;
  const Epi epi{&args, d.has_res, d.has_blend};
  const TX* x = static_cast<const TX*>(args.x.p);
  TY* y = static_cast<TY*>(args.y.p);
  const uint16_t* abf = reinterpret_cast<const uint16_t*>(pk.a);
  ex.pool->parallel_for(base_items * chunks, [&](int64_t b, int64_t e, int tid) {
    float* panel = ex.scratch[tid];                                       // K x NT floats (+1 zero row)
    uint16_t* bp = reinterpret_cast<uint16_t*>(panel + (K + 1) * NT);     // K2 x NT x 2 bf16
    int64_t packed_key = -1;
    for (int64_t it = b; it < e; ++it) {
      const int64_t ch = it % chunks, key = it / chunks;
      const int64_t t = key % tiles, g = (key / tiles) % G, n = key / (tiles * G);
      const int64_t p0 = t * NT;
      const int np = int(std::min<int64_t>(NT, P - p0));
      if (key != packed_key) {
        pack_tile<TX>(panel, d, x + n * args.x.sn + g * cin_g * args.x.sc, args.x.sc, p0, np);
        for (int i = 0; i < NT; ++i) panel[K * NT + i] = 0.f;  // odd K: the pair's second row
        for (int64_t k2 = 0; k2 < K2; ++k2)
          for (int j = 0; j < NV; ++j)
            _mm512_storeu_si512(bp + (k2 * NT + j * VW) * 2, bf16_pairs(panel + 2 * k2 * NT + j * VW, panel + (2 * k2 + 1) * NT + j * VW));
        packed_key = key;
      }
      const int64_t cb0 = ch * per_chunk, cb1 = std::min(cb, cb0 + per_chunk);
      for (int64_t c = cb0; c < cb1; ++c) {
        R acc[MR][NV];
        for (int r = 0; r < MR; ++r)
          for (int j = 0; j < NV; ++j) acc[r][j] = V::zero();
        const int32_t* a = reinterpret_cast<const int32_t*>(abf + (g * cb + c) * K2 * MR * 2);
        const uint16_t* bb = bp;
        for (int64_t k2 = 0; k2 < K2; ++k2) {
          __m512bh bv[NV];
          for (int j = 0; j < NV; ++j) bv[j] = (__m512bh)_mm512_loadu_si512(bb + j * VW * 2);
          for (int r = 0; r < MR; ++r) {
            const __m512bh ar = (__m512bh)_mm512_set1_epi32(a[r]);
            for (int j = 0; j < NV; ++j) acc[r][j] = _mm512_dpbf16_ps(acc[r][j], ar, bv[j]);
          }
          a += MR;
          bb += NT * 2;
        }
        const float* bias = pk.bias + (g * cb + c) * MR;
        for (int r = 0; r < MR; ++r) {
          const int64_t co = c * MR + r;
          if (co >= cout_g) break;
          const int64_t coa = g * cout_g + co;
          const R bv = V::set1(bias[r]);
          const int64_t oy = n * args.y.sn + coa * args.y.sc + p0;
          const int64_t orr = n * args.res.sn + coa * args.res.sc + p0;
          const int64_t oa = n * args.blend_a.sn + coa * args.blend_a.sc + p0;
          const int64_t ob = n * args.blend_b.sn + coa * args.blend_b.sc + p0;
          for (int j = 0; j < NV; ++j) {
            const int lanes = np - j * VW;
            if (lanes <= 0) break;
            const bool full = lanes >= VW;
            const M m = V::first(lanes);
            R v = act_apply(V::add(acc[r][j], bv), d.act);
            v = epi.apply(v, oy + j * VW, orr + j * VW, oa + j * VW, ob + j * VW, m, full);
            if (full) V::store(y + oy + j * VW, v);
            else V::store(m, y + oy + j * VW, v);
          }
        }
      }
    }
  });
}

void conv_gemm_bf16(const ConvDesc& d, const PackedConv& pk, const ConvArgs& a, const Exec& ex) {
  const bool xh = a.x.dt == DType::F16, yh = a.y.dt == DType::F16;
  if (!xh && !yh) conv_gemm_bf16_t<float, float>(d, pk, a, ex);
  else if (!xh && yh) conv_gemm_bf16_t<float, half_t>(d, pk, a, ex);
  else if (xh && !yh) conv_gemm_bf16_t<half_t, float>(d, pk, a, ex);
  else conv_gemm_bf16_t<half_t, half_t>(d, pk, a, ex);
}

}  // namespace
#endif
