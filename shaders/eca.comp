#version 450
#extension GL_GOOGLE_include_directive : require
// eca — ECA channel weights: s[n, c] = sigmoid(sum_k w[k] pooled[n, c - pad + k]) (FP32).
// Bindings: 1 S out (f32), 2 pooled (f32), 3 w (sfp, K taps). pi[16] = (N, C, K, pad).
// Global id: x = c, y = n.
#include "common.glsl"
BUF_F32_RW(1, Sb)
BUF_F32_RO(2, Pb)
BUF_RO(3, Wb)

void main() {
  const int C = PI(PI_ECA_SHAPE).y, K = PI(PI_ECA_SHAPE).z, pad = PI(PI_ECA_SHAPE).w;
  const int c = int(GLOBAL_ID.x), n = int(GLOBAL_ID.y);
  if (c >= C || n >= PI(PI_ECA_SHAPE).x) return;
  float acc = 0.0;
  for (int k = 0; k < K; ++k) {
    const int ic = c - pad + k;
    if (ic >= 0 && ic < C) acc += float(Wb[VOFF(2) + k]) * Pb[VOFF(1) + n * C + ic];
  }
  Sb[VOFF(0) + n * C + c] = sigmoid_f(acc);
}
