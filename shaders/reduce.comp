#version 450
#extension GL_GOOGLE_include_directive : require
// reduce — mean over H, W or both (GlobalAveragePool, ReduceMean on axes 2/3, CA pooling), FP32
// accumulation, one workgroup per output element with a shared-memory tree. Views: 0 Y (sfp),
// 1 X, 2 Yf (f32 scratch; spec 16 = 1 writes here instead). Spec 14 = reduce H, 15 = reduce W.
// pi[16] = input (N, C, H, W). Workgroup id: x = w (0 when reduced), y = h, z = n * C + c.
#include "common.glsl"
layout(constant_id = SPEC_REDUCE_H) const int RED_H = 1;
layout(constant_id = SPEC_REDUCE_W) const int RED_W = 1;
layout(constant_id = SPEC_REDUCE_OUT_F32) const int OUT_F32 = 0;
BUF_WO(1, Yb)
BUF_RO(2, Xb)
BUF_F32_RW(3, Yf)
shared float red[256];

void main() {
  const int C = PI(PI_DIMS).y, H = PI(PI_DIMS).z, W = PI(PI_DIMS).w;
  const int ow = int(GROUP_ID.x), oh = int(GROUP_ID.y);
  const int nc = int(GROUP_ID.z), n = nc / C, c = nc - n * C;
  const int RH = RED_H != 0 ? H : 1, RW = RED_W != 0 ? W : 1;
  const int tid = int(gl_LocalInvocationIndex), nt = int(gl_WorkGroupSize.x * gl_WorkGroupSize.y);
  float s = 0.0;
  for (int i = tid; i < RH * RW; i += nt) {
    const int rh = i / RW, rw = i - rh * RW;
    s += float(Xb[vat(1, n, c, RED_H != 0 ? rh : oh, RED_W != 0 ? rw : ow)]);
  }
  red[tid] = s;
  barrier();
  for (int k = nt / 2; k > 0; k >>= 1) {
    if (tid < k) red[tid] += red[tid + k];
    barrier();
  }
  if (tid == 0) {
    const float m = red[0] / float(RH * RW);
    const int oi = vat(OUT_F32 != 0 ? 2 : 0, n, c, RED_H != 0 ? 0 : oh, RED_W != 0 ? 0 : ow);
    if (OUT_F32 != 0) Yf[oi] = m; else Yb[oi] = sfp(m);
  }
}
