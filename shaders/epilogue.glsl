// epilogue.glsl — conv-family bindings, parameters and the fused epilogue:
//   v = act(acc + bias);  v = v * A + (1 - v) * B  (blend);  v += R  (residual);  Y = v
// Views/bindings: 0 Y, 1 X, 2 W (dense [OC, Cg, KH, KW]), 3 bias, 4 R, 5 A, 6 B.
// Params: pi[16] = (N, C, H, W), pi[17] = (OC, OH, OW, groups), pi[18] = (pad_t, pad_l, dil_h, dil_w),
//         pi[19] = (stride_h, stride_w, Cg, OCg), pf[0] = (alpha, beta).
// Spec constants (plan::SpecId): 1 activation, 2 KH, 3 KW, 4 stride h, 5 stride w, 7 bias, 8 residual, 9 blend.
layout(constant_id = 1) const int ACT = 0;
layout(constant_id = 2) const int KH = 1;
layout(constant_id = 3) const int KW = 1;
layout(constant_id = 4) const int SH = 1;
layout(constant_id = 5) const int SW = 1;
layout(constant_id = 7) const int HAS_BIAS = 0;
layout(constant_id = 8) const int HAS_RES = 0;
layout(constant_id = 9) const int HAS_BLEND = 0;

BUF_WO(1, Yb)
BUF_RO(2, Xb)
BUF_RO(3, Wb)
BUF_RO(4, Bb)
BUF_RO(5, Rb)
BUF_RO(6, Ab)
BUF_RO(7, Gb)

#define P_N pi[16].x
#define P_C pi[16].y
#define P_H pi[16].z
#define P_W pi[16].w
#define P_OC pi[17].x
#define P_OH pi[17].y
#define P_OW pi[17].z
#define P_PT pi[18].x
#define P_PL pi[18].y
#define P_DH pi[18].z
#define P_DW pi[18].w
#define P_CG pi[19].z
#define P_OCG pi[19].w

float bias_of(int oc) { return HAS_BIAS != 0 ? float(Bb[VOFF(3) + oc]) : 0.0; }

void store_out(int n, int oc, int oh, int ow, float acc) {
  float v = activate(ACT, acc + bias_of(oc), pf[0].x, pf[0].y);
  if (HAS_BLEND != 0) v = v * float(Ab[vat(5, n, oc, oh, ow)]) + (1.0 - v) * float(Gb[vat(6, n, oc, oh, ow)]);
  if (HAS_RES != 0) v += float(Rb[vat(4, n, oc, oh, ow)]);
  Yb[vat(0, n, oc, oh, ow)] = sfp(v);
}
