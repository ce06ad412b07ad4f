#version 450
#extension GL_GOOGLE_include_directive : require
// pool4 — mean over H, W or both of an NC4HW4 tensor read as RGBA texels (4 channels per fetch),
// FP32 accumulation. One invocation per (n, channel quad, output line): a line is an output row
// (mean over W), an output column (mean over H) or the whole plane (both). Views: 0 Y (sfp) or
// 2 Yf (f32; spec 16 = 1), any layout, written element by element; 1 X (texel binding 10).
// Spec 14 = reduce H, 15 = reduce W. pi[16] = input (N, C, H, W). Global id x = flattened
// (n, quad, line).
#include "common.glsl"
#include "texel4.glsl"
layout(constant_id = SPEC_REDUCE_H) const int RED_H = 1;
layout(constant_id = SPEC_REDUCE_W) const int RED_W = 1;
layout(constant_id = SPEC_REDUCE_OUT_F32) const int OUT_F32 = 0;
BUF_WO(1, Yb)
BUF_F32_RW(3, Yf)
layout(binding = 10) uniform samplerBuffer TX;

void main() {
  const int N = PI(PI_DIMS).x, C = PI(PI_DIMS).y, H = PI(PI_DIMS).z, W = PI(PI_DIMS).w, C4 = (C + 3) / 4;
  const int L = RED_H != 0 ? (RED_W != 0 ? 1 : W) : H;  // output lines per quad
  const int t = int(GLOBAL_ID.x);
  if (t >= N * C4 * L) return;
  const int line = t % L, nq = t / L, n = nq / C4, c4 = nq - n * C4;
  const int RH = RED_H != 0 ? H : 1, RW = RED_W != 0 ? W : 1;
  const int oh = RED_H != 0 ? 0 : line, ow = RED_W != 0 ? 0 : line;
  vec4 s = vec4(0);
  for (int h = 0; h < RH; ++h) {
    const int ih = RED_H != 0 ? h : oh;
    vec4 r = vec4(0);
    for (int w = 0; w < RW; ++w) r += texelFetch(TX, tat(1, n, c4, ih, RED_W != 0 ? w : ow));
    s += r;
  }
  const vec4 m = s / float(RH * RW);
  [[unroll]] for (int l = 0; l < 4; ++l) {
    const int c = 4 * c4 + l;
    if (c >= C) break;
    const int oi = vat(OUT_F32 != 0 ? 2 : 0, n, c, oh, ow);
    if (OUT_F32 != 0) Yf[oi] = m[l]; else Yb[oi] = sfp(m[l]);
  }
}
