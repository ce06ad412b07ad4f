// conv_params.glsl — spec constants and parameter-block fields shared by every conv-family shader
// (conv, conv1x1, dwconv through epilogue.glsl; conv4, dw4 through epilogue4.glsl).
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

#define P_N PI(16).x
#define P_C PI(16).y
#define P_H PI(16).z
#define P_W PI(16).w
#define P_OC PI(17).x
#define P_OH PI(17).y
#define P_OW PI(17).z
#define P_PT PI(18).x
#define P_PL PI(18).y
#define P_DH PI(18).z
#define P_DW PI(18).w
#define P_CG PI(19).z
#define P_OCG PI(19).w
