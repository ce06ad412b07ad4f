#version 450
#extension GL_GOOGLE_include_directive : require
// gqa — one-query global attention, pass 1 of 2 (split over positions, flash-decoding style), FP32:
// workgroup (j, b) takes positions [j CH, (j + 1) CH), CH = 16 x workgroup size, computes
// s_p = scale q . K[:, p], its max m_j, e_p = exp(s_p - m_j), l_j = sum e_p and
// acc_j[d] = sum_p e_p V[d, p], and writes (m_j, l_j, acc_j[0..D)) to partials [B][NWG][D + 2].
// Memory O(N / CH * D); nothing N x N, no FP16 sum. Views: 0 partials (f32), 1 q (b, d, 0, 0),
// 2 K and 3 V: (b, d, h, w) with p = h W + w (plain or NC4HW4). pi[16] = (B, D, N, NWG),
// pi[17].x = W, pf[0].x = scale.
#include "common.glsl"
BUF_F32_RW(1, Pt)
BUF_RO(2, Qb)
BUF_RO(3, Kb)
BUF_RO(4, Vb)
#define PPT 16
shared float sq[512];
shared float se[PPT * 256];
shared float red[256];

void main() {
  const int D = PI(PI_GQA_SHAPE).y, N = PI(PI_GQA_SHAPE).z, NWG = PI(PI_GQA_SHAPE).w;
  const int j = int(GROUP_ID.x), b = int(GROUP_ID.y);
  const int tid = int(gl_LocalInvocationIndex), nt = int(gl_WorkGroupSize.x);
  const int CH = PPT * nt, p0 = j * CH, cnt = min(CH, N - p0);
  for (int d = tid; d < D; d += nt) sq[d] = float(Qb[vat(1, b, d, 0, 0)]) * PF(PF_GQA_SCALE).x;
  barrier();
  float mx = -3.402823e38;
  for (int i = tid; i < cnt; i += nt) {
    const int p = p0 + i, ph = p / PI(PI_GQA_WIDTH).x, pw = p - ph * PI(PI_GQA_WIDTH).x;
    float s = 0.0;
    for (int d = 0; d < D; ++d) s += sq[d] * float(Kb[vat(2, b, d, ph, pw)]);
    se[i] = s;
    mx = max(mx, s);
  }
  red[tid] = mx;
  barrier();
  for (int k = nt / 2; k > 0; k >>= 1) {
    if (tid < k) red[tid] = max(red[tid], red[tid + k]);
    barrier();
  }
  const float m = red[0];
  barrier();
  float l = 0.0;
  for (int i = tid; i < cnt; i += nt) {
    const float e = exp(se[i] - m);
    se[i] = e;
    l += e;
  }
  red[tid] = l;
  barrier();
  for (int k = nt / 2; k > 0; k >>= 1) {
    if (tid < k) red[tid] += red[tid + k];
    barrier();
  }
  const int base = VOFF(0) + (b * NWG + j) * (D + 2);
  if (tid == 0) { Pt[base] = m; Pt[base + 1] = red[0]; }
  for (int d = tid; d < D; d += nt) {
    float acc = 0.0;
    int ph = p0 / PI(PI_GQA_WIDTH).x, pw = p0 - ph * PI(PI_GQA_WIDTH).x;
    for (int i = 0; i < cnt; ++i) {
      acc += se[i] * float(Vb[vat(3, b, d, ph, pw)]);
      if (++pw == PI(PI_GQA_WIDTH).x) { pw = 0; ++ph; }
    }
    Pt[base + 2 + d] = acc;
  }
}
