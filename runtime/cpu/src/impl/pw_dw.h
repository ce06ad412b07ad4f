// The fused 1x1 conv -> depthwise conv (-> 1x1 project conv) by row bands (intermediates in per-thread
// scratch).
// Internal linkage (anonymous namespace); see kernels_impl.h.
#pragma once

#include <cstring>

#include "conv_gemm.h"
#include "depthwise.h"

namespace {

// ------------------------------------------------------------------ fused producer -> depthwise
// The producer conv's output for a band of rows and a group of channel blocks goes to per-thread
// scratch (FP32, L2-sized) and the depthwise conv reads it from there: the intermediate tensor never
// touches memory. Bands overlap by the depthwise halo (kept from the band before within a work chunk).
// The producer is a 1x1 expand conv (pixel tiles straight from the input planes) or a dense conv the
// GEMM conv runs by rows (pw_dw_dense: each row tile through fill_window + ukernel_win, as conv_gemm_t).
// With a project conv (pj, TY = float: the depthwise output goes to scratch) each band's depthwise
// output [C][RB][ow] follows the producer planes in scratch and the project GEMM runs over the band's
// pixels, through the GEMM conv's epilogue (conv_store) into pja's y; a project residual that is the
// producer's output (pja->res.p null, stride-1 depthwise) is read from the scratch rows.
template <typename TX, typename TY>
void pw_dw_t(const ConvDesc& pw, const PackedConv& pk, const ConvDesc& dw, const float* dww, const float* dwb, const ConvArgs& pa,
             const ConvArgs& da, const ConvDesc* pj, const PackedConv* pjk, const ConvArgs* pja, const Exec& ex) {
  const int64_t W = pw.ow, H = pw.oh, P = H * W, cb = pk.cblocks, C = pw.cout;
  const int K = dw.kh, S = dw.sh;
  const bool dense = pw_dw_dense(pw), dense_s2 = dense && !conv_rowmode(pw, NT);  // (dense: conv_rowmode or _s2)
  const int64_t win_floats = pw_dw_window_floats(NT, VW, pw), lw = conv_window_width(NT, VW, pw);
  const PwDwGeometry geo = pw_dw_geometry(MR, pw, dw, pj != nullptr, win_floats);
  const int64_t RB = geo.band_rows, rows_max = geo.rows, G = geo.group;  // output rows per band, rows held, blocks per group
  const int64_t groups = (cb + G - 1) / G, bands = (dw.oh + RB - 1) / RB;
  using PlaneFn = void (*)(const ConvDesc&, const ConvArgs&, const Epi&, const float*, const float*, int64_t, int64_t, int64_t, int64_t,
                           float*);
  PlaneFn fn = dw_plane<0, 1, float, TY>;
  if (dw.kh == dw.kw && (dw.sw == 1 || dw.sw == 2) && dw.sh == dw.sw) {
    const bool s1 = dw.sw == 1;
    if (dw.kw == 3) fn = s1 ? dw_plane<3, 1, float, TY> : dw_plane<3, 2, float, TY>;
    else if (dw.kw == 5) fn = s1 ? dw_plane<5, 1, float, TY> : dw_plane<5, 2, float, TY>;
    else if (dw.kw == 7) fn = s1 ? dw_plane<7, 1, float, TY> : dw_plane<7, 2, float, TY>;
  }
  const Epi depi{&da, dw.has_res, dw.has_blend};
  const TX* x = static_cast<const TX*>(pa.x.p);
  const int64_t plane = rows_max * W;                           // scratch plane stride (floats)
  const int64_t dplane = RB * dw.ow;                            // project input: depthwise output plane (floats)
  // scratch: producer planes, the depthwise output (project only), the producer's window (dense only)
  const int64_t win_off = (G * MR * (plane + (pj ? dplane : 0)) + 15) / 16 * 16;
  const bool res_scratch = pj && pj->has_res && !pja->res.p;
  ex.pool->parallel_for(pw.n * groups * bands, [&](int64_t b, int64_t e, int tid) {
    float* scr = ex.scratch[tid];
    float* win = scr + win_off;
    // The scratch holds expanded rows [s0, s1) of (sn, sg); the next band of the same group keeps
    // its overlap (moved to the front) and expands only the rows it adds: within a chunk of
    // consecutive bands no row is expanded twice.
    int64_t sn = -1, sg = -1, s0 = 0, s1 = 0;
    for (int64_t it = b; it < e; ++it) {
      const int64_t band = it % bands, grp = (it / bands) % groups, n = it / (bands * groups);
      const int64_t oh0 = band * RB, oh1 = std::min(dw.oh, oh0 + RB);
      const int64_t ih0 = std::max<int64_t>(0, oh0 * S - dw.pt), ih1 = std::min<int64_t>(H, (oh1 - 1) * S - dw.pt + K);
      const int64_t c0 = grp * G, c1 = std::min(cb, c0 + G);
      const int64_t cfirst = c0 * MR, clast = std::min(C, c1 * MR);
      int64_t from = ih0;
      if (n == sn && grp == sg && ih0 >= s0 && ih0 <= s1) {
        const int64_t keep = std::min(s1, ih1) - ih0;
        if (keep > 0 && ih0 > s0)
          for (int64_t c = 0; c < clast - cfirst; ++c)
            std::memmove(scr + c * plane, scr + c * plane + (ih0 - s0) * W, size_t(keep * W) * sizeof(float));
        from = std::max(ih0, std::min(s1, ih1));
      }
      sn = n, sg = grp, s0 = ih0, s1 = ih1;
      const TX* xn = x + n * pa.x.sn;
      // (a) producer rows [from, ih1) of channel blocks [c0, c1) into scratch [(c - c0)*MR + r][ih - ih0][W]
      auto put = [&](int64_t c, const R (&acc)[MR][NV], int64_t p0, int np) {
        const float* bias = pk.bias + c * MR;
        for (int r = 0; r < MR; ++r) {
          if (c * MR + r >= C) break;
          float* o = scr + ((c - c0) * MR + r) * plane + (p0 - ih0 * W);
          const R bv = V::set1(bias[r]);
          with_act(pw.act, [&](auto f) VILRT_HOT_INLINE_LAMBDA {
            for (int j = 0; j < NV; ++j) {
              const int lanes = np - j * VW;
              if (lanes <= 0) break;
              const R v = f(V::add(acc[r][j], bv));
              if (lanes >= VW) V::store(o + j * VW, v);
              else V::store(V::first(lanes), o + j * VW, v);
            }
          });
        }
      };
      if (dense) {
        for (int64_t ih = from; ih < ih1; ++ih)
          for (int64_t ow0 = 0; ow0 < W; ow0 += NT) {
            const int np = int(std::min<int64_t>(NT, W - ow0));
            if (dense_s2) fill_window<TX, 2>(win, lw, pw, xn, pa.x.sc, ih, ow0, pw.cin);
            else fill_window<TX>(win, lw, pw, xn, pa.x.sc, ih, ow0, pw.cin);
            for (int64_t c = c0; c < c1; ++c) {
              R acc[MR][NV];
              const float* a = pk.a + c * pk.k * MR;
              if (dense_s2) ukernel_win<2>(a, win, lw, pw, pw.cin, acc);
              else ukernel_win(a, win, lw, pw, pw.cin, acc);
              put(c, acc, ih * W + ow0, np);
            }
          }
      } else {
        for (int64_t p0 = from * W; p0 < ih1 * W; p0 += NT) {
          const int np = int(std::min<int64_t>(NT, ih1 * W - p0));
          for (int64_t c = c0; c < c1; ++c) {
            R acc[MR][NV];
            const float* a = pk.a + c * pk.k * MR;
            if (np < NT) ukernel<true>(a, xn + p0, pa.x.sc, pk.k, np, acc);
            else if (c == c0) ukernel<false, TX, NV, true>(a, xn + p0, pa.x.sc, pk.k, np, acc);  // the first block streams B
            else ukernel<false>(a, xn + p0, pa.x.sc, pk.k, np, acc);
            put(c, acc, p0, np);
          }
        }
      }
      // (b) depthwise over the band, reading the scratch planes (row ih at (ih - ih0) * W)
      ConvArgs a2 = da;
      a2.x = Planes{nullptr, DType::F32, 0, plane};
      a2.x.p = reinterpret_cast<void*>(reinterpret_cast<uintptr_t>(scr) - uintptr_t((ih0 * W + cfirst * plane) * int64_t(sizeof(float))));
      float* dscr = scr + G * MR * plane;  // the band's depthwise output (project conv only): row oh at (oh - oh0) * ow
      if (pj) {
        a2.y = Planes{nullptr, DType::F32, 0, dplane};
        a2.y.p = reinterpret_cast<void*>(reinterpret_cast<uintptr_t>(dscr) - uintptr_t(oh0 * dw.ow * int64_t(sizeof(float))));
      }
      for (int64_t c = cfirst; c < clast; ++c) fn(dw, a2, depi, dww, dwb, n, c, oh0, oh1, nullptr);
      if (!pj) continue;
      // (c) the project 1x1 over the band's pixels, all C depthwise channels its reduction
      const int64_t bp = (oh1 - oh0) * dw.ow, q0 = oh0 * dw.ow;
      ConvArgs ja = *pja;
      if (res_scratch) {  // the residual is the producer's output: scratch row ih at (ih - ih0) * W (dw.ow == W)
        ja.res = Planes{nullptr, DType::F32, 0, plane};
        ja.res.p = reinterpret_cast<void*>(reinterpret_cast<uintptr_t>(scr) - uintptr_t(ih0 * W * int64_t(sizeof(float))));
      }
      const Epi pepi{&ja, pj->has_res, pj->has_blend};
      for (int64_t p0 = 0; p0 < bp; p0 += NT) {
        const int np = int(std::min<int64_t>(NT, bp - p0));
        for (int64_t c = 0; c < pjk->cblocks; ++c) {
          R acc[MR][NV];
          const float* a = pjk->a + c * pjk->k * MR;
          if (np < NT) ukernel<true>(a, dscr + p0, dplane, pjk->k, np, acc);
          else ukernel<false>(a, dscr + p0, dplane, pjk->k, np, acc);
          if (ja.y.dt == DType::F16) conv_store(*pj, *pjk, ja, pepi, static_cast<half_t*>(ja.y.p), acc, 0, c, n, q0 + p0, np);
          else conv_store(*pj, *pjk, ja, pepi, static_cast<float*>(ja.y.p), acc, 0, c, n, q0 + p0, np);
        }
      }
    }
  }, pw.n * P * pk.k * C + (pj ? pw.n * dw.oh * dw.ow * pjk->k * pj->cout : 0));
}

void pw_dw(const ConvDesc& pw, const PackedConv& pk, const ConvDesc& dw, const float* dww, const float* dwb, const ConvArgs& pa,
           const ConvArgs& da, const ConvDesc* pj, const PackedConv* pjk, const ConvArgs* pja, const Exec& ex) {
  const bool xh = pa.x.dt == DType::F16, yh = !pj && da.y.dt == DType::F16;  // (with pj, dw writes FP32 scratch)
  if (!xh && !yh) pw_dw_t<float, float>(pw, pk, dw, dww, dwb, pa, da, pj, pjk, pja, ex);
  else if (!xh && yh) pw_dw_t<float, half_t>(pw, pk, dw, dww, dwb, pa, da, pj, pjk, pja, ex);
  else if (xh && !yh) pw_dw_t<half_t, float>(pw, pk, dw, dww, dwb, pa, da, pj, pjk, pja, ex);
  else pw_dw_t<half_t, half_t>(pw, pk, dw, dww, dwb, pa, da, pj, pjk, pja, ex);
}

}  // namespace
