#version 450
#extension GL_GOOGLE_include_directive : require
// softmax — along one axis, one workgroup per row, FP32: max, sum of exp, normalise (three passes
// over the row; any length, e.g. N = 119,808). Element (o, i, k) of a row = view (0, o, i, k):
// strides (-, outer, inner, axis). Views: 0 Y, 1 X. pi[16] = (outer, inner, len, -).
// Workgroup id: x = i, y = o.
#include "common.glsl"
BUF_WO(1, Yb)
BUF_RO(2, Xb)
shared float red[256];

void main() {
  const int len = PI(PI_SOFTMAX_SHAPE).z;
  const int i = int(GROUP_ID.x), o = int(GROUP_ID.y);
  const int tid = int(gl_LocalInvocationIndex), nt = int(gl_WorkGroupSize.x);
  float mx = -3.402823e38;
  for (int k = tid; k < len; k += nt) mx = max(mx, float(Xb[vat(1, 0, o, i, k)]));
  red[tid] = mx;
  barrier();
  for (int s = nt / 2; s > 0; s >>= 1) {
    if (tid < s) red[tid] = max(red[tid], red[tid + s]);
    barrier();
  }
  const float m = red[0];
  barrier();
  float sum = 0.0;
  for (int k = tid; k < len; k += nt) sum += exp(float(Xb[vat(1, 0, o, i, k)]) - m);
  red[tid] = sum;
  barrier();
  for (int s = nt / 2; s > 0; s >>= 1) {
    if (tid < s) red[tid] += red[tid + s];
    barrier();
  }
  const float inv = 1.0 / red[0];
  for (int k = tid; k < len; k += nt) Yb[vat(0, 0, o, i, k)] = sfp(exp(float(Xb[vat(1, 0, o, i, k)]) - m) * inv);
}
