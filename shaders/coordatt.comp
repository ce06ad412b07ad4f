#version 450
#extension GL_GOOGLE_include_directive : require
// coordatt — Coordinate Attention maps over pooled [N, C, P] (P = H + W; p < H: mean over W, else
// mean over H), FP32. Spec 14 = 0: hid[n, m, p] = act(b1[m] + sum_c W1[m, c] pooled[n, c, p]);
// 1: a[n, c, p] = sigmoid(b[c] + sum_m Wx[c, m] hid[n, m, p]) with (Wh, bh) for p < H, (Ww, bw) else.
// Bindings: 1 out (f32), 2 in (f32), 3 W1 | Wh, 4 b1 | bh, 5 Ww, 6 bw. Spec 1 = act.
// pi[16] = (N, C, M, P), pi[17] = (H, W, -, -). Global id: x = p, y = m | c, z = n.
#include "common.glsl"
layout(constant_id = SPEC_ACTIVATION) const int ACT = 2;
layout(constant_id = SPEC_COORD_ATT_MODE) const int MODE = 0;
layout(constant_id = SPEC_COORD_ATT_PACKED_MAPS) const int PACKED_MAPS = 0;  // mode 1: write maps as [N][C4][P][4] (scale4's texels)
BUF_F32_RW(1, Ob)
BUF_F32_RO(2, Ib)
BUF_RO(3, Wa)
BUF_RO(4, Ba)
BUF_RO(5, Wc)
BUF_RO(6, Bc)

void main() {
  const int C = PI(PI_COORD_ATT_SHAPE).y, M = PI(PI_COORD_ATT_SHAPE).z, P = PI(PI_COORD_ATT_SHAPE).w, H = PI(PI_COORD_ATT_HW).x;
  const int p = int(GLOBAL_ID.x), r = int(GLOBAL_ID.y), n = int(GLOBAL_ID.z);
  if (p >= P) return;
  if (MODE == 0) {
    if (r >= M) return;
    float acc = float(Ba[VOFF(3) + r]);
    for (int c = 0; c < C; ++c) acc += float(Wa[VOFF(2) + r * C + c]) * Ib[VOFF(1) + (n * C + c) * P + p];
    Ob[VOFF(0) + (n * M + r) * P + p] = activate(ACT, acc, 0.2, 0.5);
  } else {
    if (r >= C) return;
    const bool hp = p < H;
    float acc = hp ? float(Ba[VOFF(3) + r]) : float(Bc[VOFF(5) + r]);
    for (int m = 0; m < M; ++m) {
      const float wv = hp ? float(Wa[VOFF(2) + r * M + m]) : float(Wc[VOFF(4) + r * M + m]);
      acc += wv * Ib[VOFF(1) + (n * M + m) * P + p];
    }
    const int C4 = (C + 3) / 4;
    Ob[VOFF(0) + (PACKED_MAPS != 0 ? ((n * C4 + r / 4) * P + p) * 4 + r % 4 : (n * C + r) * P + p)] = sigmoid_f(acc);
  }
}
