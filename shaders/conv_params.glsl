// conv_params.glsl — spec constants and parameter-block fields shared by every conv-family shader
// (conv, conv1x1, dwconv through epilogue.glsl; conv4, dw4 through epilogue4.glsl).
// Params: pi[16] = (N, C, H, W), pi[17] = (OC, OH, OW, groups), pi[18] = (pad_t, pad_l, dil_h, dil_w),
//         pi[19] = (stride_h, stride_w, Cg, OCg), pf[0] = (alpha, beta).
// Spec constants (plan::SpecId): 1 activation, 2 KH, 3 KW, 4 stride h, 5 stride w, 7 bias, 8 residual, 9 blend.
layout(constant_id = SPEC_ACTIVATION) const int ACT = 0;
layout(constant_id = SPEC_KERNEL_H) const int KH = 1;
layout(constant_id = SPEC_KERNEL_W) const int KW = 1;
layout(constant_id = SPEC_STRIDE_H) const int SH = 1;
layout(constant_id = SPEC_STRIDE_W) const int SW = 1;
layout(constant_id = SPEC_HAS_BIAS) const int HAS_BIAS = 0;
layout(constant_id = SPEC_HAS_RESIDUAL) const int HAS_RES = 0;
layout(constant_id = SPEC_HAS_BLEND) const int HAS_BLEND = 0;

#define P_N PI(PI_DIMS).x
#define P_C PI(PI_DIMS).y
#define P_H PI(PI_DIMS).z
#define P_W PI(PI_DIMS).w
#define P_OC PI(PI_CONV_OUT).x
#define P_OH PI(PI_CONV_OUT).y
#define P_OW PI(PI_CONV_OUT).z
#define P_PT PI(PI_CONV_PAD_DIL).x
#define P_PL PI(PI_CONV_PAD_DIL).y
#define P_DH PI(PI_CONV_PAD_DIL).z
#define P_DW PI(PI_CONV_PAD_DIL).w
#define P_CG PI(PI_CONV_STRIDE).z
#define P_OCG PI(PI_CONV_STRIDE).w
