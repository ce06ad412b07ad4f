#version 450
#extension GL_GOOGLE_include_directive : require
// dw4 — depthwise k x k convolution (groups = C = OC) over NC4HW4 tensors read as RGBA texels: the
// 4 channels of a texel are 4 independent depthwise filters, so one vec4 FMA per tap and pixel.
// Weights are DwTexel-packed (kernels.h). Each invocation computes NPX consecutive output columns of
// one channel quad; each tap row's input segment is fetched once and reused by every kw.
// Global id: x = (output row, column tile) flattened; z = n * ceil(C / 4) + channel quad.
#include "common.glsl"
#include "epilogue4.glsl"
layout(constant_id = SPEC_TEXEL_NPX) const int NPX = 8;
layout(constant_id = SPEC_DILATION_W) const int DILW = 1;
const int SEG = (NPX - 1) * SW + (KW - 1) * DILW + 1;

void main() {
  const int C = P_C, H = P_H, W = P_W, OH = P_OH, OW = P_OW;
  const int C4 = (C + 3) / 4;
  const int n = int(GROUP_ID.z) / C4, c4 = int(GROUP_ID.z) % C4;
  const int t = int(GLOBAL_ID.x);
  const int owt = (OW + NPX - 1) / NPX;
  const int oh = t / owt, ow0 = (t - oh * owt) * NPX;
  if (oh >= OH) return;
  const ivec4 xs = TST(1);
  const int xc = TOFF(1) + n * xs.x + c4 * xs.y;
  const int wc = TOFF(2) + c4 * KH * KW;
  vec4 acc[NPX];
  [[unroll]] for (int j = 0; j < NPX; ++j) acc[j] = vec4(0);
  [[dont_unroll]] for (int kh = 0; kh < KH; ++kh) {  // a runtime loop: JIT time grows with fetch sites
    const int ih = oh * SH - P_PT + kh * P_DH;
    const bool rowok = ih >= 0 && ih < H;
    const int xr = xc + clamp(ih, 0, H - 1) * xs.z;
    const int iw0 = ow0 * SW - P_PL;
    vec4 seg[SEG];
    [[unroll]] for (int s = 0; s < SEG; ++s) {
      const int iw = iw0 + s;
      seg[s] = (rowok && iw >= 0 && iw < W) ? texelFetch(TX, xr + clamp(iw, 0, W - 1) * xs.w) : vec4(0);
    }
    [[unroll]] for (int kw = 0; kw < KW; ++kw) {
      const vec4 w = texelFetch(TW, wc + kh * KW + kw);
      [[unroll]] for (int j = 0; j < NPX; ++j) acc[j] += w * seg[j * SW + kw * DILW];
    }
  }
  const vec4 b = bias4(c4);
  [[unroll]] for (int j = 0; j < NPX; ++j)
    if (ow0 + j < OW) store4(n, c4, oh, ow0 + j, acc[j] + b);
}
