#version 450
#extension GL_GOOGLE_include_directive : require
// layernorm — normalisation over the trailing len elements of each row, FP32 mean / variance
// (two passes), optional affine. Views: 0 Y, 1 X (row r, element k = (0, 0, r, k)), 2 scale,
// 3 bias. pi[16] = (rows, len, has_scale, has_bias), pf[0].x = eps. Workgroup id x = row.
#include "common.glsl"
BUF_WO(1, Yb)
BUF_RO(2, Xb)
BUF_RO(3, Sc)
BUF_RO(4, Bi)
shared float red[256];

void main() {
  const int len = PI(PI_LAYER_NORM_SHAPE).y, r = int(GROUP_ID.x);
  const int tid = int(gl_LocalInvocationIndex), nt = int(gl_WorkGroupSize.x);
  float s = 0.0;
  for (int k = tid; k < len; k += nt) s += float(Xb[vat(1, 0, 0, r, k)]);
  red[tid] = s;
  barrier();
  for (int q = nt / 2; q > 0; q >>= 1) {
    if (tid < q) red[tid] += red[tid + q];
    barrier();
  }
  const float mean = red[0] / float(len);
  barrier();
  float v = 0.0;
  for (int k = tid; k < len; k += nt) {
    const float d = float(Xb[vat(1, 0, 0, r, k)]) - mean;
    v += d * d;
  }
  red[tid] = v;
  barrier();
  for (int q = nt / 2; q > 0; q >>= 1) {
    if (tid < q) red[tid] += red[tid + q];
    barrier();
  }
  const float inv = inversesqrt(red[0] / float(len) + PF(PF_EPS).x);
  for (int k = tid; k < len; k += nt) {
    float y = (float(Xb[vat(1, 0, 0, r, k)]) - mean) * inv;
    if (PI(PI_LAYER_NORM_SHAPE).z != 0) y *= float(Sc[VOFF(2) + k]);
    if (PI(PI_LAYER_NORM_SHAPE).w != 0) y += float(Bi[VOFF(3) + k]);
    Yb[vat(0, 0, 0, r, k)] = sfp(y);
  }
}
