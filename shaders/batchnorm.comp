#version 450
#extension GL_GOOGLE_include_directive : require
// batchnorm — inference BatchNorm y = (x - mean[c]) / sqrt(var[c] + eps) * scale[c] + bias[c].
// Views: 0 Y, 1 X, 2 scale, 3 bias, 4 mean, 5 var. pi[16] = (N, C, H, W), pf[0].x = eps.
// Global id: x = w, y = h, z = n * C + c.
#include "common.glsl"
BUF_WO(1, Yb)
BUF_RO(2, Xb)
BUF_RO(3, Sc)
BUF_RO(4, Bi)
BUF_RO(5, Mu)
BUF_RO(6, Va)

void main() {
  const int C = PI(PI_DIMS).y, H = PI(PI_DIMS).z, W = PI(PI_DIMS).w;
  const int w = int(GLOBAL_ID.x), h = int(GROUP_ID.y);  // local y = z = 1
  const int nc = int(GROUP_ID.z), n = nc / C, c = nc - n * C;
  if (w >= W || h >= H) return;
  const float inv = inversesqrt(float(Va[VOFF(5) + c]) + PF(PF_EPS).x);
  const float x = float(Xb[vat(1, n, c, h, w)]);
  Yb[vat(0, n, c, h, w)] = sfp((x - float(Mu[VOFF(4) + c])) * inv * float(Sc[VOFF(2) + c]) + float(Bi[VOFF(3) + c]));
}
