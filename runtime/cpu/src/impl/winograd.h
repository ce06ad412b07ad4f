// Winograd F(4x4, 3x3) convolution for dense stride-1 3x3 convs (groups 1, dilation 1): per block of
// NT output tiles (4x4 pixels each, consecutive in row-major tile order), the input transform
// B^T d B of every input channel goes into per-thread scratch, 36 tile GEMMs (the conv GEMM's
// micro-kernel over Cin) multiply it with the weights transformed at engine load (G g G^T,
// pack_winograd in ops/winograd.cpp), and the output transform A^T m A writes the block's pixels with
// the conv epilogue (bias, activation, blend, residual) applied on the way out. No transformed tensor
// larger than one tile block exists. Written over the SIMD layer: vectors run across tiles.
// Internal linkage (anonymous namespace); see kernels_impl.h.
#pragma once

#include "conv_gemm.h"

namespace {

// 1-D input transform B^T (F(4,3), points 0, +-1, +-2): 6 values in, 6 out.
inline void wino_bt(const R (&d)[6], R (&o)[6]) {
  const R c4 = V::set1(4.f), c5 = V::set1(5.f), c2 = V::set1(2.f);
  o[0] = V::add(V::fnma(c5, d[2], V::mul(c4, d[0])), d[4]);
  const R a = V::fnma(c4, d[2], d[4]), b = V::fnma(c4, d[1], d[3]);  // d4 - 4 d2, d3 - 4 d1
  o[1] = V::add(a, b);
  o[2] = V::sub(a, b);
  const R e = V::sub(d[4], d[2]), f = V::mul(c2, V::sub(d[3], d[1]));  // d4 - d2, 2 (d3 - d1)
  o[3] = V::add(e, f);
  o[4] = V::sub(e, f);
  o[5] = V::add(V::fnma(c5, d[3], V::mul(c4, d[1])), d[5]);
}

// 1-D output transform A^T: 6 values in, 4 out.
inline void wino_at(const R (&m)[6], R (&o)[4]) {
  const R s12 = V::add(m[1], m[2]), d12 = V::sub(m[1], m[2]), s34 = V::add(m[3], m[4]), d34 = V::sub(m[3], m[4]);
  o[0] = V::add(V::add(m[0], s12), s34);
  o[1] = V::fma(V::set1(2.f), d34, d12);
  o[2] = V::fma(V::set1(4.f), s34, s12);
  o[3] = V::add(V::fma(V::set1(8.f), d34, d12), m[5]);
}

// Scratch layout (floats, per thread; winograd_scratch_floats): vp[36][cin][NT] | mb[kWinogradGroup][36][MR][NT] |
// stage[16][NT] | gather[36][NT] | row[4*NT + 3*VW + 64] (the output rows; the input gather's rows).

// Prefetch columns [x0, x0 + n) of an input row (clamped to [0, w)), at most 16 cache lines (a tile
// block's row span is 4 NT + 2 elements: 13 lines as FP32): the next channel's rows of a tile block,
// short runs in planes far apart that the hardware prefetchers do not follow (without it the input
// transform of c3_32to16_192x624 spent 45 % of its samples waiting on its row loads, 15 % with it).
// GCC 12 deletes conditional prefetches once this is inlined (a loop bounded by `bytes` too); the
// empty asm on each address keeps them.
template <typename TX>
inline void prefetch_span(const TX* row, int64_t x0, int64_t n, int64_t w) {
  const int64_t a = std::max<int64_t>(0, x0), b = std::min<int64_t>(w, x0 + n);
  const char* p = reinterpret_cast<const char*>(row + a);
  const int64_t bytes = (b - a) * int64_t(sizeof(TX)) + (reinterpret_cast<uintptr_t>(p) & 63);
  for (int k = 0; k < 16; ++k)
    if (int64_t(k) * 64 < bytes) {
      const char* q = p + k * 64;
      __asm__ volatile("" ::"r"(q));
      __builtin_prefetch(q);
    }
}

// The input transform of tiles [t0, t0 + nt) of image xg (channel stride sc), channels [c0, c1),
// into vp; lanes from nt up to the next whole vector are zero. The 6x6 patches are gathered per
// run of lanes that share a tile row: each of its 6 input rows is copied once (zero outside the
// image) into rowb, and patch column j of every lane is element 4 l + j of rowb: the 6 columns of a
// vector of lanes come from one deinterleave (V::load_s4x6).
template <typename TX>
void wino_input(const ConvDesc& d, const TX* __restrict xg, int64_t sc, int64_t tw, int64_t t0, int nt, int64_t c0, int64_t c1,
                float* __restrict vp, float* __restrict gt, float* __restrict rowb) {
  const int64_t cin = d.cin;
  const int lanes = (nt + VW - 1) / VW * VW;
  for (int64_t c = c0; c < c1; ++c) {
    const TX* xc = xg + c * sc;
    for (int la = 0; la < nt;) {
      const int64_t ty = (t0 + la) / tw, txa = (t0 + la) % tw;
      const int lb = int(std::min<int64_t>(nt, la + (tw - txa)));  // lanes [la, lb) share tile row ty
      const int len = lb - la;
      const int64_t ix0 = txa * 4 - d.pl, span = 4 * int64_t(len) + 2;
      for (int i = 0; i < 6; ++i) {
        const int64_t iy = ty * 4 - d.pt + i;
        if (iy < 0 || iy >= d.h) {
          for (int64_t q = 0; q < span; q += VW) V::store(rowb + q, V::zero());
        } else {
          const TX* row = xc + iy * d.w;
          if (c + 1 < c1) prefetch_span(row + sc, ix0, span, d.w);
          for (int64_t q = 0; q < span; q += VW) V::store(rowb + q, load_row_padded(row, ix0 + q, d.w));
        }
        // the 6 patch columns of VW lanes at once (V::load_s4x6), B over them (the row half of
        // B^T d B) while in registers
        float* g = gt + (i * 6) * NT + la;
        for (int m = 0; m < len; m += VW) {
          R v[6], o[6];
          V::load_s4x6(rowb + 4 * m, v);
          wino_bt(v, o);
          for (int j = 0; j < 6; ++j) {
            if (len - m >= VW) V::store(g + j * NT + m, o[j]);
            else V::store(V::first(len - m), g + j * NT + m, o[j]);
          }
        }
      }
      la = lb;
    }
    for (int k = 0; k < 36; ++k)
      for (int l = nt; l < lanes; ++l) gt[k * NT + l] = 0.f;
    for (int v = 0; v < lanes; v += VW)
      for (int j = 0; j < 6; ++j) {  // ... then B^T over the rows of the patch
        R col[6], o[6];
        for (int i = 0; i < 6; ++i) col[i] = V::load(gt + (i * 6 + j) * NT + v);
        wino_bt(col, o);
        for (int i = 0; i < 6; ++i) V::store(vp + ((i * 6 + j) * cin + c) * NT + v, o[i]);
      }
  }
}

// The output transform of block c (its 36 GEMM results in mb[pos][MR][NT]) with the epilogue.
template <int NVV, typename TY>
void wino_out(const ConvDesc& d, const PackedConv& pk, const ConvArgs& args, const Epi& epi, TY* y, int64_t n, int64_t tw, int64_t t0,
              int nt, int64_t c, const float* mb, float* stage, float* rowb) {
  const int64_t cout = d.cout;
  for (int r = 0; r < MR; ++r) {
    const int64_t co = c * MR + r;
    if (co >= cout) break;
    const R bv = V::set1(pk.bias[c * MR + r]);
    for (int v = 0; v < NVV * VW; v += VW) {
      R tmp[4][6];
      for (int j = 0; j < 6; ++j) {
        R m[6], o[4];
        for (int i = 0; i < 6; ++i) m[i] = V::load(mb + ((i * 6 + j) * MR + r) * NT + v);
        wino_at(m, o);
        for (int i = 0; i < 4; ++i) tmp[i][j] = o[i];
      }
      for (int i = 0; i < 4; ++i) {
        R o[4];
        wino_at(tmp[i], o);
        for (int j = 0; j < 4; ++j) V::store(stage + (i * 4 + j) * NT + v, V::add(o[j], bv));
      }
    }
    // Tile rows of the block: rows of contiguous pixels, the epilogue as the GEMM conv's.
    for (int la = 0; la < nt;) {
      const int64_t ty = (t0 + la) / tw, txa = (t0 + la) % tw;
      const int lb = int(std::min<int64_t>(nt, la + (tw - txa)));  // lanes [la, lb) share tile row ty
      const int64_t x0 = txa * 4, x1 = std::min<int64_t>(d.ow, (txa + (lb - la)) * 4);
      const int len = int(x1 - x0);
      for (int i = 0; i < 4; ++i) {
        const int64_t oy = ty * 4 + i;
        if (oy >= d.oh) break;
        // rowb[4 t + j] = stage[i * 4 + j][la + t]: two rounds of 2-way interleave (a scalar copy
        // was 45 % of wino_block's samples on c3_32to16_192x624). Lanes past the run (up to the
        // next whole vector of tiles; within stage, or gt after it) land past len, unused.
        const float* s0 = stage + (i * 4) * NT + la;
        for (int t = 0; t < (len + 3) / 4; t += VW) {
          alignas(64) float ev[2 * VW], od[2 * VW];
          V::store_interleave(ev, V::load(s0 + t), V::load(s0 + 2 * NT + t));
          V::store_interleave(od, V::load(s0 + NT + t), V::load(s0 + 3 * NT + t));
          V::store_interleave(rowb + 4 * t, V::load(ev), V::load(od));
          V::store_interleave(rowb + 4 * t + 2 * VW, V::load(ev + VW), V::load(od + VW));
        }
        const int64_t p0 = oy * d.ow + x0;
        const int64_t oyo = n * args.y.sn + co * args.y.sc + p0, orr = n * args.res.sn + co * args.res.sc + p0;
        const int64_t oa = n * args.blend_a.sn + co * args.blend_a.sc + p0, ob = n * args.blend_b.sn + co * args.blend_b.sc + p0;
        with_act(d.act, [&](auto f) VILRT_HOT_INLINE_LAMBDA {
          for (int k = 0; k < len; k += VW) {
            const bool full = len - k >= VW;
            const M m = V::first(len - k);
            const R val = epi.apply(f(V::load(rowb + k)), oyo + k, orr + k, oa + k, ob + k, m, full);
            if (full) V::store(y + oyo + k, val);
            else V::store(m, y + oyo + k, val);
          }
        });
      }
      la = lb;
    }
  }
}

// The tile GEMMs and output transforms of output-channel blocks [c0, c1) (at most kWinogradGroup)
// for tiles [t0, t0 + nt) of image n, from the transformed input vp; NVV vectors of tiles
// (nt <= NVV * VW). Position-major: each position's input panel (cin x NT) serves every block of
// the group while it is in cache, instead of the whole transformed input once per block.
template <int NVV, typename TY>
void wino_block(const ConvDesc& d, const PackedConv& pk, const ConvArgs& args, const Epi& epi, TY* y, int64_t n, int64_t tw, int64_t t0,
                int nt, int64_t c0, int64_t c1, const float* vp, float* mb, float* stage, float* rowb) {
  const int64_t cb = pk.cblocks, cin = d.cin;
  for (int pos = 0; pos < 36; ++pos)
    for (int64_t c = c0; c < c1; ++c) {
      R acc[MR][NV];
      ukernel<false, float, NVV, false, true>(pk.a + (pos * cb + c) * cin * MR, vp + pos * cin * NT, NT, cin, nt, acc);
      float* o = mb + ((c - c0) * 36 + pos) * MR * NT;
      for (int r = 0; r < MR; ++r)
        for (int j = 0; j < NVV; ++j) V::store(o + r * NT + j * VW, acc[r][j]);
    }
  for (int64_t c = c0; c < c1; ++c) wino_out<NVV, TY>(d, pk, args, epi, y, n, tw, t0, nt, c, mb + (c - c0) * 36 * MR * NT, stage, rowb);
}

template <typename TY>
void wino_block_any(const ConvDesc& d, const PackedConv& pk, const ConvArgs& args, const Epi& epi, TY* y, int64_t n, int64_t tw,
                    int64_t t0, int nt, int64_t c0, int64_t c1, const float* vp, float* mb, float* stage, float* rowb) {
  for (int64_t g0 = c0; g0 < c1; g0 += kWinogradGroup) {
    const int64_t g1 = std::min(c1, g0 + kWinogradGroup);
    if (nt <= VW) wino_block<1, TY>(d, pk, args, epi, y, n, tw, t0, nt, g0, g1, vp, mb, stage, rowb);
    else if (nt <= 2 * VW) wino_block<2, TY>(d, pk, args, epi, y, n, tw, t0, nt, g0, g1, vp, mb, stage, rowb);
    else wino_block<NV, TY>(d, pk, args, epi, y, n, tw, t0, nt, g0, g1, vp, mb, stage, rowb);
  }
}

template <typename TX, typename TY>
void conv_winograd_t(const ConvDesc& d, const PackedConv& pk, const ConvArgs& args, const Exec& ex) {
  const int64_t th = (d.oh + 3) / 4, tw = (d.ow + 3) / 4, tiles = th * tw, nblocks = (tiles + NT - 1) / NT;
  const int64_t cb = pk.cblocks, cin = d.cin;
  const int T = ex.pool->threads();
  const int64_t base_items = d.n * nblocks;
  const Epi epi{&args, d.has_res, d.has_blend};
  const TX* x = static_cast<const TX*>(args.x.p);
  TY* y = static_cast<TY*>(args.y.p);
  auto parts = [&](int tid, float*& vp, float*& mb, float*& stage, float*& gt, float*& rowb) {
    vp = ex.scratch[tid];
    mb = vp + 36 * cin * NT;
    stage = mb + 36 * kWinogradGroup * MR * NT;
    gt = stage + 16 * NT;
    rowb = gt + 36 * NT;
  };
  if (T > 1 && base_items < 2 * T && cb >= 2 * T) {
    // Fewer than two tile blocks per thread (small feature maps): each block's input transform is done
    // once, split by channel across the pool into thread 0's buffer, and the output-channel blocks
    // are then shared out, instead of every thread redoing the transform for its channel blocks.
    float* vp0 = ex.scratch[0];
    for (int64_t key = 0; key < base_items; ++key) {
      const int64_t blk = key % nblocks, n = key / nblocks, t0 = blk * NT;
      const int nt = int(std::min<int64_t>(NT, tiles - t0));
      ex.pool->parallel_for(cin, [&](int64_t c0, int64_t c1, int tid) {
        float *vp, *mb, *stage, *gt, *rowb;
        parts(tid, vp, mb, stage, gt, rowb);
        wino_input<TX>(d, x + n * args.x.sn, args.x.sc, tw, t0, nt, c0, c1, vp0, gt, rowb);
      }, cin * 36 * NT * 8);
      // groups of output-channel blocks, small enough for two per thread
      const int64_t per = std::clamp<int64_t>(cb / (2 * T), 1, kWinogradGroup), groups = (cb + per - 1) / per;
      ex.pool->parallel_for(groups, [&](int64_t g0, int64_t g1, int tid) {
        float *vp, *mb, *stage, *gt, *rowb;
        parts(tid, vp, mb, stage, gt, rowb);
        for (int64_t g = g0; g < g1; ++g)
          wino_block_any<TY>(d, pk, args, epi, y, n, tw, t0, nt, g * per, std::min(cb, (g + 1) * per), vp0, mb, stage, rowb);
      });
    }
    return;
  }
  // Work items split the output-channel blocks only as far as the threads need (each split redoes
  // the block's input transform): about two items per thread.
  const ChunkSplit split = split_cblocks(cb, base_items, 2 * T);
  const int64_t chunks = split.chunks, per_chunk = split.per_chunk;
  ex.pool->parallel_for(base_items * chunks, [&](int64_t b, int64_t e, int tid) {
    float *vp, *mb, *stage, *gt, *rowb;
    parts(tid, vp, mb, stage, gt, rowb);
    int64_t done_key = -1;
    for (int64_t it = b; it < e; ++it) {
      const int64_t ch = it % chunks, key = it / chunks, blk = key % nblocks, n = key / nblocks;
      const int64_t t0 = blk * NT;
      const int nt = int(std::min<int64_t>(NT, tiles - t0));
      if (key != done_key) {
        wino_input<TX>(d, x + n * args.x.sn, args.x.sc, tw, t0, nt, 0, cin, vp, gt, rowb);
        done_key = key;
      }
      const int64_t cb0 = ch * per_chunk, cb1 = std::min(cb, cb0 + per_chunk);
      wino_block_any<TY>(d, pk, args, epi, y, n, tw, t0, nt, cb0, cb1, vp, mb, stage, rowb);
    }
  });
}

void conv_winograd(const ConvDesc& d, const PackedConv& pk, const ConvArgs& a, const Exec& ex) {
  const bool xh = a.x.dt == DType::F16, yh = a.y.dt == DType::F16;
  if (!xh && !yh) conv_winograd_t<float, float>(d, pk, a, ex);
  else if (!xh && yh) conv_winograd_t<float, half_t>(d, pk, a, ex);
  else if (xh && !yh) conv_winograd_t<half_t, float>(d, pk, a, ex);
  else conv_winograd_t<half_t, half_t>(d, pk, a, ex);
}

}  // namespace
