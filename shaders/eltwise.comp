#version 450
#extension GL_GOOGLE_include_directive : require
// eltwise — element-wise ops over the output's logical (n, c, h, w); inputs are views with their
// own strides (0 = broadcast), so one source covers unary ops, numpy-broadcast binary ops, the gate
// blend, plain copies between layouts/strides (reorder, concat slices, slice, transpose) and the
// sigmoid / threshold output. Views: 0 Y, 1 A, 2 B, 3 C. Spec 14: op (below). pi[16] = (N, C, H, W);
// pf[0] = (alpha, beta, threshold, -). Global id: x = w, y = h, z = n * C + c.
// Spec 17 = 1 (texel path: Y and every operand NC4HW4 on texel boundaries, channels not broadcast):
// operands read as RGBA texels (bindings 10..12), Y written as 4-vectors, one channel quad per
// invocation; global id x = flattened (n, quad, h, w). Spec 17 = 2: Y as in 1, operands of any layout
// (broadcast included) read as single-channel texels, element by element (e.g. NCHW -> NC4HW4).
#include "common.glsl"
#include "texel4.glsl"
layout(constant_id = SPEC_ELTWISE_OP) const int OP = 0;
layout(constant_id = SPEC_ELTWISE_TEX) const int TEX = 0;
// Op codes (vilrt_op_codes.glsl, from the op table): ACT_* activations (ACT_NONE = copy), EW_ERF,
// EW_SQRT, EW_THRESHOLD (A >= t ? 1 : 0); EW_ADD .. EW_POW; EW_GATE_BLEND A * B + (1 - A) * C.
BUF_WO(1, Yb)
BUF_RO(2, Ab)
BUF_RO(3, Bb)
BUF_RO(4, Cb)
layout(binding = 10) uniform samplerBuffer TA;
layout(binding = 11) uniform samplerBuffer TB;
layout(binding = 12) uniform samplerBuffer TC;

float unary(float a) {
  if (OP == 0) return a;
  if (OP == EW_ERF) return erf_approx(a);
  if (OP == EW_SQRT) return sqrt(a);
  if (OP == EW_THRESHOLD) return a >= PF(PF_ACT).z ? 1.0 : 0.0;
  return activate(OP, a, PF(PF_ACT).x, PF(PF_ACT).y);
}
float binary(float a, float b) {
  if (OP == EW_ADD) return a + b;
  if (OP == EW_SUB) return a - b;
  if (OP == EW_MUL) return a * b;
  if (OP == EW_DIV) return a / b;
  return pow(a, b);
}

// Operand k at (n, quad c4, h, w): one RGBA texel (spec 17 = 1) or four single-channel texels of
// any layout (2; lanes past C read channel C - 1, masked at the store).
vec4 load4(samplerBuffer T, int k, int n, int c4, int h, int w, int C) {
  if (TEX == 1) return texelFetch(T, tat(k, n, c4, h, w));
  return vec4(texelFetch(T, vat(k, n, min(4 * c4, C - 1), h, w)).x, texelFetch(T, vat(k, n, min(4 * c4 + 1, C - 1), h, w)).x,
              texelFetch(T, vat(k, n, min(4 * c4 + 2, C - 1), h, w)).x, texelFetch(T, vat(k, n, min(4 * c4 + 3, C - 1), h, w)).x);
}

void main_texel() {
  const int N = PI(PI_DIMS).x, C = PI(PI_DIMS).y, H = PI(PI_DIMS).z, W = PI(PI_DIMS).w, C4 = (C + 3) / 4;
  const int t = int(GLOBAL_ID.x);
  if (t >= N * C4 * H * W) return;
  const int w = t % W, r = t / W, h = r % H, nq = r / H, n = nq / C4, c4 = nq - n * C4;
  const vec4 a = load4(TA, 1, n, c4, h, w, C);
  vec4 v;
  if (OP == 0) {
#if defined(SFP_F16)
    v = sat_f16(a);  // a copy may convert an FP32 source (make_copy)
#else
    v = a;
#endif
  } else if (OP < EW_FIRST_BINARY) {
    v = vec4(unary(a.x), unary(a.y), unary(a.z), unary(a.w));
  } else if (OP < EW_FIRST_TERNARY) {
    const vec4 b = load4(TB, 2, n, c4, h, w, C);
    v = vec4(binary(a.x, b.x), binary(a.y, b.y), binary(a.z, b.z), binary(a.w, b.w));
  } else {
    v = a * load4(TB, 2, n, c4, h, w, C) + (vec4(1.0) - a) * load4(TC, 3, n, c4, h, w, C);
  }
  STORE4(vat4(0, n, c4, h, w), mix(vec4(0), v, quad_lanes(c4, C)));
}

void main() {
  if (TEX != 0) { main_texel(); return; }
  const int C = PI(PI_DIMS).y, H = PI(PI_DIMS).z, W = PI(PI_DIMS).w;
  const int w = int(GLOBAL_ID.x), h = int(GROUP_ID.y);  // local y = z = 1
  const int nc = int(GROUP_ID.z), n = nc / C, c = nc - n * C;
  if (w >= W || h >= H) return;
  const int yi = vat(0, n, c, h, w);
  if (OP == 0) { Yb[yi] = Ab[vat(1, n, c, h, w)]; return; }
  if (OP < EW_FIRST_BINARY) {
    const float a = float(Ab[vat(1, n, c, h, w)]);
    float v;
    if (OP == EW_ERF) v = erf_approx(a);
    else if (OP == EW_SQRT) v = sqrt(a);
    else if (OP == EW_THRESHOLD) v = a >= PF(PF_ACT).z ? 1.0 : 0.0;
    else v = activate(OP, a, PF(PF_ACT).x, PF(PF_ACT).y);
    Yb[yi] = sfp(v);
    return;
  }
  if (OP < EW_FIRST_TERNARY) {
    const afp a = afp(Ab[vat(1, n, c, h, w)]), b = afp(Bb[vat(2, n, c, h, w)]);
    afp v;
    if (OP == EW_ADD) v = a + b;
    else if (OP == EW_SUB) v = a - b;
    else if (OP == EW_MUL) v = a * b;
    else if (OP == EW_DIV) v = afp(float(a) / float(b));
    else v = afp(pow(float(a), float(b)));
    Yb[yi] = sfp(v);
    return;
  }
  const float g = float(Ab[vat(1, n, c, h, w)]);
  Yb[yi] = sfp(g * float(Bb[vat(2, n, c, h, w)]) + (1.0 - g) * float(Cb[vat(3, n, c, h, w)]));
}
