// epilogue.glsl — conv-family bindings, parameters and the fused epilogue:
//   v = act(acc + bias);  v = v * A + (1 - v) * B  (blend);  v += R  (residual);  Y = v
// Views/bindings: 0 Y, 1 X, 2 W (dense [OC, Cg, KH, KW]), 3 bias, 4 R, 5 A, 6 B.
// Parameters and spec constants: conv_params.glsl.
#include "conv_params.glsl"

BUF_WO(1, Yb)
BUF_RO(2, Xb)
BUF_RO(3, Wb)
BUF_RO(4, Bb)
BUF_RO(5, Rb)
BUF_RO(6, Ab)
BUF_RO(7, Gb)

float bias_of(int oc) { return HAS_BIAS != 0 ? float(Bb[VOFF(3) + oc]) : 0.0; }

void store_out(int n, int oc, int oh, int ow, float acc) {
  float v = activate(ACT, acc + bias_of(oc), PF(PF_ACT).x, PF(PF_ACT).y);
  if (HAS_BLEND != 0) v = v * float(Ab[vat(5, n, oc, oh, ow)]) + (1.0 - v) * float(Gb[vat(6, n, oc, oh, ow)]);
  if (HAS_RES != 0) v += float(Rb[vat(4, n, oc, oh, ow)]);
  Yb[vat(0, n, oc, oh, ow)] = sfp(v);
}
