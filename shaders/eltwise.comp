#version 450
#extension GL_GOOGLE_include_directive : require
// eltwise — element-wise ops over the output's logical (n, c, h, w); inputs are views with their
// own strides (0 = broadcast), so one source covers unary ops, numpy-broadcast binary ops, the gate
// blend, plain copies between layouts/strides (reorder, concat slices, slice, transpose) and the
// sigmoid / threshold output. Views: 0 Y, 1 A, 2 B, 3 C. Spec 14: op (below). pi[16] = (N, C, H, W);
// pf[0] = (alpha, beta, threshold, -). Global id: x = w, y = h, z = n * C + c.
#include "common.glsl"
layout(constant_id = 14) const int OP = 0;
// 0..6 activations (plan::Activation; 0 = copy), 7 erf, 8 sqrt, 10 threshold (A >= t ? 1 : 0),
// 20 add, 21 sub, 22 mul, 23 div, 24 pow, 30 gate blend A * B + (1 - A) * C.
BUF_WO(1, Yb)
BUF_RO(2, Ab)
BUF_RO(3, Bb)
BUF_RO(4, Cb)

void main() {
  const int C = PI(16).y, H = PI(16).z, W = PI(16).w;
  const int w = int(gl_GlobalInvocationID.x), h = int(gl_WorkGroupID.y);  // local y = z = 1
  const int nc = int(gl_WorkGroupID.z), n = nc / C, c = nc - n * C;
  if (w >= W || h >= H) return;
  const int yi = vat(0, n, c, h, w);
  if (OP == 0) { Yb[yi] = Ab[vat(1, n, c, h, w)]; return; }
  if (OP < 20) {
    const float a = float(Ab[vat(1, n, c, h, w)]);
    float v;
    if (OP == 7) v = erf_approx(a);
    else if (OP == 8) v = sqrt(a);
    else if (OP == 10) v = a >= PF(0).z ? 1.0 : 0.0;
    else v = activate(OP, a, PF(0).x, PF(0).y);
    Yb[yi] = sfp(v);
    return;
  }
  if (OP < 30) {
    const afp a = afp(Ab[vat(1, n, c, h, w)]), b = afp(Bb[vat(2, n, c, h, w)]);
    afp v;
    if (OP == 20) v = a + b;
    else if (OP == 21) v = a - b;
    else if (OP == 22) v = a * b;
    else if (OP == 23) v = afp(float(a) / float(b));
    else v = afp(pow(float(a), float(b)));
    Yb[yi] = sfp(v);
    return;
  }
  const float g = float(Ab[vat(1, n, c, h, w)]);
  Yb[yi] = sfp(g * float(Bb[vat(2, n, c, h, w)]) + (1.0 - g) * float(Cb[vat(3, n, c, h, w)]));
}
