// Dense / grouped convolution as a blocked GEMM (implicit im2col, row-direct micro-kernel for
// stride-1 rows, fused epilogue). Also provides MR / NT and the micro-kernels the fused pw->dw and
// BF16 paths reuse.
// Internal linkage (anonymous namespace); see kernels_impl.h.
#pragma once

#include "common.h"

namespace {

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

// The next tile's bytes of a B row (NT elements further on), prefetched while this tile computes:
// a conv that reads its B rows straight from the input planes (a new plane every few k steps) gets
// no help from the hardware prefetchers, whose streams are a few lines long there.
template <typename T>
inline void prefetch_next_tile(const T* row) {
  const char* p = reinterpret_cast<const char*>(row + NT);
  for (int64_t o = 0; o < int64_t(NT * sizeof(T)) + 63; o += 64) __builtin_prefetch(p + o);
}

// How far ahead (elements of A, 128 k steps: 4 KB) the micro-kernels prefetch their weights. Deep
// layers stream them from L3 or memory; the hardware prefetchers alone left the Winograd tile GEMMs
// and the deep 1x1s waiting (LiteViLNet 384x1248, 2 threads: Winograd convs 15.3 -> 12.8 ms, 1x1s
// 20.6 -> 19.7; 1, 2 and 8 KB ahead measured slower than 4).
constexpr int64_t kPrefetchA = 128 * MR;

// The MR x (NVV vectors) register tile over K; NVV < NV serves tiles of at most NVV * VW pixels
// (small feature maps, the last tile of a plane) without computing lanes that are thrown away; it
// sets out[.][0, NVV) only. PF: prefetch the B rows of the next tile of pixels (B read from the
// input planes). PFA: prefetch A kPrefetchA ahead.
template <bool MASK, typename TB, int NVV = NV, bool PF = false, bool PFA = false>
inline void ukernel(const float* __restrict a, const TB* __restrict b, int64_t ldb, int64_t K, int np, R (&out)[MR][NV]) {
  R acc[MR][NVV];  // a local array of exactly NVV columns stays in registers (out's unused ones kept it in memory)
  for (int r = 0; r < MR; ++r)
    for (int j = 0; j < NVV; ++j) acc[r][j] = V::zero();
  M m[NVV];
  if constexpr (MASK)
    for (int j = 0; j < NVV; ++j) m[j] = V::first(np - j * VW);
  for (int64_t k = 0; k < K; ++k) {
    R bv[NVV];
    for (int j = 0; j < NVV; ++j) bv[j] = MASK ? V::load(m[j], b + j * VW) : V::load(b + j * VW);
    if constexpr (PF) prefetch_next_tile(b);
    if constexpr (PFA) __builtin_prefetch(a + kPrefetchA);
    for (int r = 0; r < MR; ++r) {
      const R ar = V::set1(a[r]);
      for (int j = 0; j < NVV; ++j) acc[r][j] = V::fma(ar, bv[j], acc[r][j]);
    }
    a += MR;
    b += ldb;
  }
  for (int r = 0; r < MR; ++r)
    for (int j = 0; j < NVV; ++j) out[r][j] = acc[r][j];
}

// Lanes l of row[c0 + 2 l], zero outside [0, w): the stride-2 window's phases. The unmasked load
// reads row[c0 .. c0 + 2 VW), so it is taken only where all of that lies inside the row.
template <typename TX>
VILRT_HOT_INLINE R load_row_padded_s2(const TX* row, int64_t c0, int64_t w) {
  if (c0 >= 0 && c0 + 2 * VW <= w) return V::load_s2_all(row + c0);
  const int lo = int(std::clamp<int64_t>((1 - c0) / 2, 0, VW));
  const int hi = c0 >= w ? 0 : int(std::clamp<int64_t>((w - 1 - c0) / 2 + 1, 0, VW));
  return lo >= hi ? V::zero() : V::load_s2(V::range(lo, hi), row + c0);
}

// The row-direct path's input window of one tile: every channel's kh rows, the tile's columns plus
// the kw halo, zero outside the image, as FP32 in win[c][kh][lw]. FP16 inputs are converted once
// instead of once per kw tap, and the micro-kernel needs no border masks (FP32 too: 3 % faster on
// LiteViLNet's high-resolution 3x3 convs than reading the planes directly). Column stride 2
// (conv_rowmode_s2): each row is [even phase | odd phase] of lw / 2 each, columns iw0 + 2 i and
// iw0 + 2 i + 1.
template <typename TX, int S = 1>
void fill_window(float* __restrict win, int64_t lw, const ConvDesc& d, const TX* __restrict x, int64_t sc, int64_t oh, int64_t ow0,
                 int64_t cin_g) {
  const int64_t iw0 = ow0 * S - d.pl;
  for (int64_t c = 0; c < cin_g; ++c)
    for (int kh = 0; kh < d.kh; ++kh) {
      float* dst = win + (c * d.kh + kh) * lw;
      const int64_t ih = oh * d.sh - d.pt + int64_t(kh) * d.dh;
      if (ih < 0 || ih >= d.h) {
        for (int64_t i = 0; i < lw; i += VW) V::store(dst + i, V::zero());
        continue;
      }
      const TX* row = x + c * sc + ih * d.w;
      if constexpr (S == 1) {
        prefetch_next_tile(row + iw0);
        for (int64_t i = 0; i < lw; i += VW) V::store(dst + i, load_row_padded(row, iw0 + i, d.w));
      } else {
        prefetch_next_tile(row + iw0 + NT);  // the next tile's 2 NT columns
        prefetch_next_tile(row + iw0 + 2 * NT);
        const int64_t lp = lw / 2;
        for (int ph = 0; ph < 2; ++ph)
          for (int64_t i = 0; i < lp; i += VW) V::store(dst + ph * lp + i, load_row_padded_s2(row, iw0 + ph + 2 * i, d.w));
      }
    }
}

// The row-direct micro-kernel over a filled window (no masks, no skipped rows: the window is zero
// there); same K order (c, kh, kw) as the packed weights. S = 2: tap offset o = kw * dw is phase
// o % 2, shifted by o / 2.
template <int S = 1>
inline void ukernel_win(const float* __restrict a, const float* __restrict win, int64_t lw, const ConvDesc& d, int64_t cin_g,
                        R (&acc)[MR][NV]) {
  for (int r = 0; r < MR; ++r)
    for (int j = 0; j < NV; ++j) acc[r][j] = V::zero();
  const int64_t rows = cin_g * d.kh;
  for (int64_t q = 0; q < rows; ++q) {
    const float* row = win + q * lw;
    for (int kw = 0; kw < d.kw; ++kw) {
      const int64_t o = int64_t(kw) * d.dw;
      const float* b = S == 1 ? row + o : row + (o & 1) * (lw / 2) + (o >> 1);
      R bv[NV];
      for (int j = 0; j < NV; ++j) bv[j] = V::load(b + j * VW);
      for (int r = 0; r < MR; ++r) {
        const R ar = V::set1(a[r]);
        for (int j = 0; j < NV; ++j) acc[r][j] = V::fma(ar, bv[j], acc[r][j]);
      }
      a += MR;
    }
  }
}

// im2col of one tile of output pixels [p0, p0 + np), input channels [c0, c1), into panel[K][NT]
// (zero padded; channel c's rows start at c * kh * kw).
template <typename TX>
void pack_tile(float* __restrict panel, const ConvDesc& d, const TX* __restrict x, int64_t sc, int64_t p0, int np, int64_t c0,
               int64_t c1) {
  struct Seg { int64_t oh, ow0; int len, off; };
  Seg segs[NT];
  int ns = 0;
  for (int off = 0; off < np;) {
    const int64_t p = p0 + off, oh = p / d.ow, ow0 = p % d.ow;
    const int len = int(std::min<int64_t>(np - off, d.ow - ow0));
    segs[ns++] = {oh, ow0, len, off};
    off += len;
  }
  float* dst = panel + c0 * d.kh * d.kw * NT;
  for (int64_t c = c0; c < c1; ++c)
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

// Tile `key` (image n, group g, pixels [p0, p0 + np)) of a GEMM conv's few-tile mode: its im2col
// panel packed into `panel` (K x NT), split by input channel across the pool.
struct SharedTile {
  int64_t n, g, p0;
  int np;
};
template <typename TX>
SharedTile pack_shared_tile(float* panel, const ConvDesc& d, const ConvArgs& args, int64_t key, int64_t tiles, int64_t K, const Exec& ex) {
  const int64_t G = d.groups, cin_g = d.cin / G, P = d.oh * d.ow;
  const int64_t t = key % tiles, g = (key / tiles) % G, n = key / (tiles * G), p0 = t * NT;
  const int np = int(std::min<int64_t>(NT, P - p0));
  const TX* xg = static_cast<const TX*>(args.x.p) + n * args.x.sn + g * cin_g * args.x.sc;
  ex.pool->parallel_for(cin_g, [&](int64_t c0, int64_t c1, int) { pack_tile<TX>(panel, d, xg, args.x.sc, p0, np, c0, c1); }, K * NT * 4);
  return {n, g, p0, np};
}

// The epilogue of one register tile: output-channel block c of group g, pixels [p0, p0 + np) of
// image n (bias, activation, blend, residual).
template <typename TY>
inline void conv_store(const ConvDesc& d, const PackedConv& pk, const ConvArgs& args, const Epi& epi, TY* y, const R (&acc)[MR][NV],
                       int64_t g, int64_t c, int64_t n, int64_t p0, int np) {
  const int64_t cout_g = d.cout / d.groups, cb = pk.cblocks;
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
    with_act(d.act, [&](auto f) VILRT_HOT_INLINE_LAMBDA {
      for (int j = 0; j < NV; ++j) {
        const int lanes = np - j * VW;
        if (lanes <= 0) break;
        const bool full = lanes >= VW;
        const M m = V::first(lanes);
        const R v = epi.apply(f(V::add(acc[r][j], bv)), oy + j * VW, orr + j * VW, oa + j * VW, ob + j * VW, m, full);
        if (full) V::store(y + oy + j * VW, v);
        else V::store(m, y + oy + j * VW, v);
      }
    });
  }
}

template <typename TX, typename TY>
void conv_gemm_t(const ConvDesc& d, const PackedConv& pk, const ConvArgs& args, const Exec& ex) {
  const int64_t P = d.oh * d.ow, tiles = (P + NT - 1) / NT, G = d.groups, cb = pk.cblocks, K = pk.k;
  const int64_t cin_g = d.cin / G;
  const bool direct = conv_direct_1x1(d);
  const int T = ex.pool->threads();
  // Row mode: stride-1 (and column-stride-2) convs over wide rows run on each tile's input window,
  // no im2col (tiles never span rows).
  const bool rows_s2 = !direct && !conv_rowmode(d, NT) && conv_rowmode_s2(d, NT);
  const bool rowmode = !direct && (conv_rowmode(d, NT) || rows_s2);
  const int64_t row_tiles = (d.ow + NT - 1) / NT;
  // The row path reads a per-tile window (fill_window; conv_scratch_floats makes room for it).
  const int64_t lw = conv_window_width(NT, VW, d);
  const int64_t ntiles = rowmode ? d.oh * row_tiles : tiles;
  const int64_t base_items = d.n * G * ntiles;
  const Epi epi{&args, d.has_res, d.has_blend};
  const TX* x = static_cast<const TX*>(args.x.p);
  TY* y = static_cast<TY*>(args.y.p);
  if (!rowmode && !direct && base_items < 2 * T) {
    // Few pixel tiles (small feature maps): each tile's im2col panel is packed once, split by input
    // channel across the pool into thread 0's buffer, then its output-channel blocks are shared
    // out; splitting the blocks into work items instead would repack the panel for every item.
    float* panel = ex.scratch[0];
    for (int64_t key = 0; key < base_items; ++key) {
      const auto [n, g, p0, np] = pack_shared_tile<TX>(panel, d, args, key, ntiles, K, ex);
      ex.pool->parallel_for(cb, [&, n = n, g = g, p0 = p0, np = np](int64_t c0, int64_t c1, int) {
        for (int64_t c = c0; c < c1; ++c) {
          R acc[MR][NV];
          const float* a = pk.a + (g * cb + c) * K * MR;
          if (np <= VW) ukernel<false, float, 1, false, true>(a, panel, NT, K, np, acc);
          else if (np <= 2 * VW) ukernel<false, float, 2, false, true>(a, panel, NT, K, np, acc);
          else ukernel<false, float, NV, false, true>(a, panel, NT, K, np, acc);
          conv_store(d, pk, args, epi, y, acc, g, c, n, p0, np);
        }
      }, cb * K * MR * NT);
    }
    return;
  }
  // Direct 1x1 convs whose packed weights outgrow L2 (the deep layers: 960 -> 480 is 1.8 MB) take
  // TG pixel tiles per work item (conv_tile_group).
  const int64_t TG = direct ? conv_tile_group(G * cb * K * MR * int64_t(sizeof(float)), K * NT * int64_t(sizeof(TX))) : 1;
  const int64_t tgroups = (ntiles + TG - 1) / TG, items = d.n * G * tgroups;
  const ChunkSplit split = split_cblocks(cb, items, 8 * T);
  const int64_t chunks = split.chunks, per_chunk = split.per_chunk;
  if (direct) {
    ex.pool->parallel_for(items * chunks, [&](int64_t b, int64_t e, int) {
      for (int64_t it = b; it < e; ++it) {
        const int64_t ch = it % chunks, key = it / chunks;
        const int64_t tg = key % tgroups, g = (key / tgroups) % G, n = key / (tgroups * G);
        const int64_t t0 = tg * TG, t1 = std::min(ntiles, t0 + TG);
        const TX* xg = x + n * args.x.sn + g * cin_g * args.x.sc;
        const int64_t cb0 = ch * per_chunk, cb1 = std::min(cb, cb0 + per_chunk);
        for (int64_t c = cb0; c < cb1; ++c) {
          const float* a = pk.a + (g * cb + c) * K * MR;
          for (int64_t t = t0; t < t1; ++t) {
            const int64_t p0 = t * NT;
            const int np = int(std::min<int64_t>(NT, P - p0));
            const TX* bx = xg + p0;
            const int64_t ldb = args.x.sc;
            R acc[MR][NV];
            if (np <= VW) ukernel<true, TX, 1, false, true>(a, bx, ldb, K, np, acc);
            else if (np <= 2 * VW) ukernel<true, TX, 2, false, true>(a, bx, ldb, K, np, acc);
            else if (np < NT) ukernel<true, TX, NV, false, true>(a, bx, ldb, K, np, acc);
            else if (c == cb0) ukernel<false, TX, NV, true, true>(a, bx, ldb, K, np, acc);  // the first block streams B
            else ukernel<false, TX, NV, false, true>(a, bx, ldb, K, np, acc);
            conv_store(d, pk, args, epi, y, acc, g, c, n, p0, np);
          }
        }
      }
    });
    return;
  }
  ex.pool->parallel_for(items * chunks, [&](int64_t b, int64_t e, int tid) {
    float* panel = ex.scratch[tid];
    int64_t packed_key = -1;
    for (int64_t it = b; it < e; ++it) {
      const int64_t ch = it % chunks, key = it / chunks;
      const int64_t t = key % ntiles, g = (key / ntiles) % G, n = key / (ntiles * G);
      const int64_t orow = rowmode ? t / row_tiles : 0, ow0 = rowmode ? (t % row_tiles) * NT : 0;
      const int64_t p0 = rowmode ? orow * d.ow + ow0 : t * NT;
      const int np = int(rowmode ? std::min<int64_t>(NT, d.ow - ow0) : std::min<int64_t>(NT, P - p0));
      const TX* xg = x + n * args.x.sn + g * cin_g * args.x.sc;
      if (key != packed_key) {
        if (rows_s2) fill_window<TX, 2>(panel, lw, d, xg, args.x.sc, orow, ow0, cin_g);
        else if (rowmode) fill_window<TX>(panel, lw, d, xg, args.x.sc, orow, ow0, cin_g);
        else pack_tile<TX>(panel, d, xg, args.x.sc, p0, np, 0, cin_g);
        packed_key = key;
      }
      const int64_t cb0 = ch * per_chunk, cb1 = std::min(cb, cb0 + per_chunk);
      for (int64_t c = cb0; c < cb1; ++c) {
        R acc[MR][NV];
        const float* a = pk.a + (g * cb + c) * K * MR;
        if (rows_s2) ukernel_win<2>(a, panel, lw, d, cin_g, acc);
        else if (rowmode) ukernel_win(a, panel, lw, d, cin_g, acc);
        else if (np <= VW) ukernel<false, float, 1, false, true>(a, panel, NT, K, np, acc);
        else if (np <= 2 * VW) ukernel<false, float, 2, false, true>(a, panel, NT, K, np, acc);
        else ukernel<false, float, NV, false, true>(a, panel, NT, K, np, acc);
        conv_store(d, pk, args, epi, y, acc, g, c, n, p0, np);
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

}  // namespace
