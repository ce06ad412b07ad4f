// BF16 dot-product GEMM conv
// Weights as BF16 pairs [g][cblock][K/2][MR][2]; each tile's im2col panel is packed in FP32, then
// converted to BF16 pairs [K/2][NT][2]; vdpbf16ps accumulates pair products in FP32 (32 MACs per
// instruction). Same epilogue as the FP32 path.
// Compiled only by kernels_avx512bf16.cpp (VILRT_CPU_BF16).
#pragma once

#include "conv_gemm.h"

#if defined(VILRT_CPU_BF16)
namespace {

inline __m512i bf16_pairs(const float* r0, const float* r1) {
  const __m512i idx = _mm512_set_epi16(31, 15, 30, 14, 29, 13, 28, 12, 27, 11, 26, 10, 25, 9, 24, 8, 23, 7, 22, 6, 21, 5, 20, 4, 19, 3, 18, 2,
                                       17, 1, 16, 0);
  const __m512bh v = _mm512_cvtne2ps_pbh(_mm512_loadu_ps(r1), _mm512_loadu_ps(r0));  // low 16 = r0, high 16 = r1
  return _mm512_permutexvar_epi16(idx, (__m512i)v);
}

// FP32 panel rows [2 k2, 2 k2 + 2) of k2 in [k0, k1) as BF16 pairs bp[k2][NT][2] (panel has a zero row K).
inline void bf16_convert(const float* panel, uint16_t* bp, int64_t k0, int64_t k1) {
  for (int64_t k2 = k0; k2 < k1; ++k2)
    for (int j = 0; j < NV; ++j)
      _mm512_storeu_si512(bp + (k2 * NT + j * VW) * 2, bf16_pairs(panel + 2 * k2 * NT + j * VW, panel + (2 * k2 + 1) * NT + j * VW));
}

// The MR x NVV-vector register tile over K2 pairs (a local accumulator of exactly NVV columns).
template <int NVV>
inline void bf16_tile(const int32_t* __restrict a, const uint16_t* __restrict bb, int64_t K2, R (&out)[MR][NV]) {
  R acc[MR][NVV];
  for (int r = 0; r < MR; ++r)
    for (int j = 0; j < NVV; ++j) acc[r][j] = V::zero();
  for (int64_t k2 = 0; k2 < K2; ++k2) {
    __m512bh bv[NVV];
    for (int j = 0; j < NVV; ++j) bv[j] = (__m512bh)_mm512_loadu_si512(bb + j * VW * 2);
    __builtin_prefetch(a + kPrefetchA);  // the weights stream from L3 on deep layers
    for (int r = 0; r < MR; ++r) {
      const __m512bh ar = (__m512bh)_mm512_set1_epi32(a[r]);
      for (int j = 0; j < NVV; ++j) acc[r][j] = _mm512_dpbf16_ps(acc[r][j], ar, bv[j]);
    }
    a += MR;
    bb += NT * 2;
  }
  for (int r = 0; r < MR; ++r)
    for (int j = 0; j < NVV; ++j) out[r][j] = acc[r][j];
}

inline void bf16_tile_any(const int32_t* a, const uint16_t* bb, int64_t K2, int np, R (&acc)[MR][NV]) {
  if (np <= VW) bf16_tile<1>(a, bb, K2, acc);
  else if (np <= 2 * VW) bf16_tile<2>(a, bb, K2, acc);
  else bf16_tile<NV>(a, bb, K2, acc);
}

// Row path (conv_rowmode): each tile's input window as BF16 channel pairs win[cp][kh][lw][2] (zero
// outside the image; an odd channel count's last pair has a zero second channel), so that tap
// (kh, kw) of pair cp is the window row shifted by kw; the weights are pairs over input channels
// [g][cblock][cp][kh][kw][MR][2] (to_bf16).
template <typename TX>
void bf16_fill_window(uint16_t* __restrict win, int64_t lw, const ConvDesc& d, const TX* __restrict x, int64_t sc, int64_t oh,
                      int64_t ow0, int64_t cin_g) {
  const __m512i idx = _mm512_set_epi16(31, 15, 30, 14, 29, 13, 28, 12, 27, 11, 26, 10, 25, 9, 24, 8, 23, 7, 22, 6, 21, 5, 20, 4, 19, 3,
                                       18, 2, 17, 1, 16, 0);
  const int64_t iw0 = ow0 - d.pl, cp_n = (cin_g + 1) / 2;
  for (int64_t cp = 0; cp < cp_n; ++cp)
    for (int kh = 0; kh < d.kh; ++kh) {
      uint16_t* dst = win + (cp * d.kh + kh) * lw * 2;
      const int64_t ih = oh - d.pt + int64_t(kh) * d.dh;
      const bool in_rows = ih >= 0 && ih < d.h, second = 2 * cp + 1 < cin_g;
      const TX* r0 = in_rows ? x + (2 * cp) * sc + ih * d.w : x;
      const TX* r1 = second ? r0 + sc : r0;
      for (int64_t i = 0; i < lw; i += VW) {
        const R v0 = in_rows ? load_row_padded(r0, iw0 + i, d.w) : V::zero();
        const R v1 = in_rows && second ? load_row_padded(r1, iw0 + i, d.w) : V::zero();
        const __m512bh p = _mm512_cvtne2ps_pbh(v1, v0);  // low 16 = channel 2cp, high 16 = 2cp + 1
        _mm512_storeu_si512(dst + i * 2, _mm512_permutexvar_epi16(idx, (__m512i)p));
      }
    }
}

inline void bf16_tile_win(const int32_t* __restrict a, const uint16_t* __restrict win, int64_t lw, const ConvDesc& d, int64_t cp_n,
                          R (&out)[MR][NV]) {
  R acc[MR][NV];
  for (int r = 0; r < MR; ++r)
    for (int j = 0; j < NV; ++j) acc[r][j] = V::zero();
  const int64_t rows = cp_n * d.kh;
  for (int64_t q = 0; q < rows; ++q) {
    const uint16_t* row = win + q * lw * 2;
    for (int kw = 0; kw < d.kw; ++kw) {
      const uint16_t* b = row + int64_t(kw) * d.dw * 2;
      __m512bh bv[NV];
      for (int j = 0; j < NV; ++j) bv[j] = (__m512bh)_mm512_loadu_si512(b + j * VW * 2);
      for (int r = 0; r < MR; ++r) {
        const __m512bh ar = (__m512bh)_mm512_set1_epi32(a[r]);
        for (int j = 0; j < NV; ++j) acc[r][j] = _mm512_dpbf16_ps(acc[r][j], ar, bv[j]);
      }
      a += MR;
    }
  }
  for (int r = 0; r < MR; ++r)
    for (int j = 0; j < NV; ++j) out[r][j] = acc[r][j];
}

template <typename TX, typename TY>
void conv_gemm_bf16_rows(const ConvDesc& d, const PackedConv& pk, const ConvArgs& args, const Exec& ex) {
  const int64_t G = d.groups, cb = pk.cblocks, cin_g = d.cin / G, cp_n = (cin_g + 1) / 2;
  const int64_t steps = cp_n * d.kh * d.kw;  // pair steps per output-channel block
  const int64_t lw = conv_window_width(NT, VW, d), row_tiles = (d.ow + NT - 1) / NT, ntiles = d.oh * row_tiles;
  const int64_t base_items = d.n * G * ntiles;
  const int T = ex.pool->threads();
  const Epi epi{&args, d.has_res, d.has_blend};
  const TX* x = static_cast<const TX*>(args.x.p);
  TY* y = static_cast<TY*>(args.y.p);
  const int32_t* abf = reinterpret_cast<const int32_t*>(pk.a);
  const ChunkSplit split = split_cblocks(cb, base_items, 8 * T);
  const int64_t chunks = split.chunks, per_chunk = split.per_chunk;
  ex.pool->parallel_for(base_items * chunks, [&](int64_t b, int64_t e, int tid) {
    uint16_t* win = reinterpret_cast<uint16_t*>(ex.scratch[tid]);
    int64_t packed_key = -1;
    for (int64_t it = b; it < e; ++it) {
      const int64_t ch = it % chunks, key = it / chunks;
      const int64_t t = key % ntiles, g = (key / ntiles) % G, n = key / (ntiles * G);
      const int64_t orow = t / row_tiles, ow0 = (t % row_tiles) * NT, p0 = orow * d.ow + ow0;
      const int np = int(std::min<int64_t>(NT, d.ow - ow0));
      if (key != packed_key) {
        bf16_fill_window<TX>(win, lw, d, x + n * args.x.sn + g * cin_g * args.x.sc, args.x.sc, orow, ow0, cin_g);
        packed_key = key;
      }
      const int64_t cb0 = ch * per_chunk, cb1 = std::min(cb, cb0 + per_chunk);
      for (int64_t c = cb0; c < cb1; ++c) {
        R acc[MR][NV];
        bf16_tile_win(abf + (g * cb + c) * steps * MR, win, lw, d, cp_n, acc);
        conv_store(d, pk, args, epi, y, acc, g, c, n, p0, np);
      }
    }
  });
}

template <typename TX, typename TY>
void conv_gemm_bf16_t(const ConvDesc& d, const PackedConv& pk, const ConvArgs& args, const Exec& ex) {
  if (conv_rowmode(d, NT)) {
    conv_gemm_bf16_rows<TX, TY>(d, pk, args, ex);
    return;
  }
  const int64_t P = d.oh * d.ow, tiles = (P + NT - 1) / NT, G = d.groups, cb = pk.cblocks, K = pk.k, K2 = (K + 1) / 2;
  const int64_t cin_g = d.cin / G;
  const int T = ex.pool->threads();
  const int64_t base_items = d.n * G * tiles;
  const Epi epi{&args, d.has_res, d.has_blend};
  const TX* x = static_cast<const TX*>(args.x.p);
  TY* y = static_cast<TY*>(args.y.p);
  const uint16_t* abf = reinterpret_cast<const uint16_t*>(pk.a);
  if (base_items < 2 * T) {
    // Few tiles (small maps): each tile is packed and converted once, split across the pool into
    // thread 0's buffers, and its output-channel blocks are shared out (as the FP32 GEMM conv).
    float* panel = ex.scratch[0];
    uint16_t* bp = reinterpret_cast<uint16_t*>(panel + (K + 1) * NT);
    for (int64_t key = 0; key < base_items; ++key) {
      const auto [n, g, p0, np] = pack_shared_tile<TX>(panel, d, args, key, tiles, K, ex);
      for (int i = 0; i < NT; ++i) panel[K * NT + i] = 0.f;  // odd K: the pair's second row
      ex.pool->parallel_for(K2, [&](int64_t k0, int64_t k1, int) { bf16_convert(panel, bp, k0, k1); }, K2 * NT * 4);
      ex.pool->parallel_for(cb, [&, n = n, g = g, p0 = p0, np = np](int64_t c0, int64_t c1, int) {
        for (int64_t c = c0; c < c1; ++c) {
          R acc[MR][NV];
          bf16_tile_any(reinterpret_cast<const int32_t*>(abf + (g * cb + c) * K2 * MR * 2), bp, K2, np, acc);
          conv_store(d, pk, args, epi, y, acc, g, c, n, p0, np);
        }
      }, cb * K * MR * NT);
    }
    return;
  }
  const ChunkSplit split = split_cblocks(cb, base_items, 8 * T);
  const int64_t chunks = split.chunks, per_chunk = split.per_chunk;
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
        pack_tile<TX>(panel, d, x + n * args.x.sn + g * cin_g * args.x.sc, args.x.sc, p0, np, 0, cin_g);
        for (int i = 0; i < NT; ++i) panel[K * NT + i] = 0.f;  // odd K: the pair's second row
        bf16_convert(panel, bp, 0, K2);
        packed_key = key;
      }
      const int64_t cb0 = ch * per_chunk, cb1 = std::min(cb, cb0 + per_chunk);
      for (int64_t c = cb0; c < cb1; ++c) {
        R acc[MR][NV];
        bf16_tile_any(reinterpret_cast<const int32_t*>(abf + (g * cb + c) * K2 * MR * 2), bp, K2, np, acc);
        conv_store(d, pk, args, epi, y, acc, g, c, n, p0, np);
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
