#version 450
#extension GL_GOOGLE_include_directive : require
// se — Squeeze-Excite weights for one image per workgroup: hid = act(W1 pooled + b1) (S values in
// shared memory), s = gate(W2 hid + b2) (FP32). Bindings: 1 S out (f32), 2 pooled (f32), 3 W1 [S, C],
// 4 b1, 5 W2 [C, S], 6 b2. Spec 1 = act, 14 = gate. pi[16] = (N, C, S, -), pf[0] = (alpha, beta).
#include "common.glsl"
layout(constant_id = SPEC_ACTIVATION) const int ACT = 1;
layout(constant_id = SPEC_SE_GATE) const int GATE = 3;
BUF_F32_RW(1, Sb)
BUF_F32_RO(2, Pb)
BUF_RO(3, W1)
BUF_RO(4, B1)
BUF_RO(5, W2)
BUF_RO(6, B2)
shared float hid[1024];

void main() {
  const int C = PI(PI_SE_SHAPE).y, S = PI(PI_SE_SHAPE).z, n = int(GROUP_ID.x);
  const int tid = int(gl_LocalInvocationIndex), nt = int(gl_WorkGroupSize.x);
  for (int j = tid; j < S; j += nt) {
    float acc = float(B1[VOFF(3) + j]);
    for (int c = 0; c < C; ++c) acc += float(W1[VOFF(2) + j * C + c]) * Pb[VOFF(1) + n * C + c];
    hid[j] = activate(ACT, acc, PF(PF_ACT).x, PF(PF_ACT).y);
  }
  barrier();
  for (int c = tid; c < C; c += nt) {
    float acc = float(B2[VOFF(5) + c]);
    for (int j = 0; j < S; ++j) acc += float(W2[VOFF(4) + c * S + j]) * hid[j];
    Sb[VOFF(0) + n * C + c] = activate(GATE, acc, PF(PF_ACT).x, PF(PF_ACT).y);
  }
}
