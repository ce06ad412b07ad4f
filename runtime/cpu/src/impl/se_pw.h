// Squeeze-excite folded into the 1x1 conv it feeds (MobileNetV3's SE -> project): the conv runs on
// the SE's input with each weight column scaled by the SE scale of its channel.
// Internal linkage (anonymous namespace); see kernels_impl.h.
#pragma once

#include "attention.h"
#include "conv_gemm.h"

namespace {

// W (s (.) x) = (W diag(s)) x: the SE scale s (c values) is computed as squeeze_excite does, the
// packed weights [cblock][K = c][MR] are copied once per run with row k times s[k] into scratch
// (after the SE's vectors, se_pw_weights_offset), and the conv reads the SE input directly. The
// scaled tensor (c x hw) is neither written nor read back; the weight copy is cout x c floats. With
// psum the pooling was done by the depthwise conv that wrote x, in its epilogue (ConvArgs::pool).
void se_pw(const Planes& x, int64_t c, int64_t hw, int64_t s, const float* w1, const float* b1, const float* w2, const float* b2,
           const Act& act, const Act& gate, const ConvDesc& pw, const PackedConv& pk, const ConvArgs& pa, const float* psum,
           int64_t row_blocks, const Exec& ex) {
  float* scale = ex.scratch[0] + c + s;
  float* a2 = ex.scratch[0] + se_pw_weights_offset(c, s);
  se_scale(x, 1, c, hw, s, w1, b1, w2, b2, act, gate, scale, ex, psum, row_blocks);
  const int64_t K = pk.k;
  ex.pool->parallel_for(pk.cblocks, [&](int64_t b, int64_t e, int) {
    for (int64_t cb = b; cb < e; ++cb) {
      const float* src = pk.a + cb * K * MR;
      float* dst = a2 + cb * K * MR;
      for (int64_t k = 0; k < K; ++k) {
        const float sk = scale[k];
        for (int r = 0; r < MR; ++r) dst[k * MR + r] = src[k * MR + r] * sk;
      }
    }
  }, pk.cblocks * K * MR);
  PackedConv scaled = pk;
  scaled.a = a2;
  ConvArgs args = pa;
  args.x = x;
  conv_gemm(pw, scaled, args, ex);
}

}  // namespace
