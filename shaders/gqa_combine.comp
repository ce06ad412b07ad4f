#version 450
#extension GL_GOOGLE_include_directive : require
// gqa_combine — pass 2: per image b, M = max_j m_j, L = sum_j l_j exp(m_j - M),
// ctx[d] = sum_j acc_j[d] exp(m_j - M) / L (FP32). Views: 0 Y (b, d, 0, 0) (sfp),
// 1 partials (f32). pi[16] = (B, D, N, NWG). Workgroup id x = b.
#include "common.glsl"
BUF_WO(1, Yb)
BUF_F32_RO(2, Pt)

void main() {
  const int D = PI(PI_GQA_SHAPE).y, NWG = PI(PI_GQA_SHAPE).w, b = int(GROUP_ID.x);
  const int tid = int(gl_LocalInvocationIndex), nt = int(gl_WorkGroupSize.x);
  const int base = VOFF(1) + b * NWG * (D + 2);
  float M = -3.402823e38;
  for (int j = 0; j < NWG; ++j) M = max(M, Pt[base + j * (D + 2)]);
  float L = 0.0;
  for (int j = 0; j < NWG; ++j) L += Pt[base + j * (D + 2) + 1] * exp(Pt[base + j * (D + 2)] - M);
  for (int d = tid; d < D; d += nt) {
    float acc = 0.0;
    for (int j = 0; j < NWG; ++j) acc += Pt[base + j * (D + 2) + 2 + d] * exp(Pt[base + j * (D + 2)] - M);
    Yb[vat(0, b, d, 0, 0)] = sfp(acc / L);
  }
}
