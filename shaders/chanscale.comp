#version 450
#extension GL_GOOGLE_include_directive : require
// chanscale — y = x * s: per channel (spec 14 = 0: s = S[n * C + c], ECA / SE apply) or the
// Coordinate-Attention product (1: s = A[(n C + c) P + H + w] * A[(n C + c) P + h], P = H + W).
// Views: 0 Y, 1 X, 2 S (f32 scratch). pi[16] = (N, C, H, W). Global id: x = w, y = h, z = n * C + c.
#include "common.glsl"
layout(constant_id = SPEC_SCALE_MODE) const int MODE = 0;
BUF_WO(1, Yb)
BUF_RO(2, Xb)
BUF_F32_RO(3, Sb)

void main() {
  const int C = PI(PI_DIMS).y, H = PI(PI_DIMS).z, W = PI(PI_DIMS).w;
  const int w = int(GLOBAL_ID.x), h = int(GROUP_ID.y);  // local y = z = 1
  const int nc = int(GROUP_ID.z), n = nc / C, c = nc - n * C;
  if (w >= W || h >= H) return;
  const int so = VOFF(2);
  const afp x = afp(Xb[vat(1, n, c, h, w)]);
  if (MODE == 0) {
    Yb[vat(0, n, c, h, w)] = sfp(x * afp(Sb[so + nc]));
  } else {
    const int base = so + nc * (H + W);
    Yb[vat(0, n, c, h, w)] = sfp(float(x) * Sb[base + H + w] * Sb[base + h]);
  }
}
