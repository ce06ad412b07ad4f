// epilogue4.glsl — bindings and the fused epilogue of the texel conv families (conv4, dw4), four
// output channels (one NC4HW4 texel) at a time:
//   v = act(acc + bias);  v = v * A + (1 - v) * B  (blend);  v += R  (residual);  zero padding lanes;  Y = v
// Slots (as in epilogue.glsl): 0 Y (storage, NC4HW4 texels), 1 X (texel binding 10), 2 W (texel 11,
// packed per WeightPack), 3 bias (storage, dense), 4 R, 5 A, 6 B. R/A/B are read through texels
// (binding 13/14/15) when spec 8 / 9 is 2, element by element from storage (binding 5/6/7) when 1.
#include "conv_params.glsl"
#include "texel4.glsl"

BUF_RO(4, Bb)
BUF_RO(5, Rb)
BUF_RO(6, Ab)
BUF_RO(7, Gb)
layout(binding = 10) uniform samplerBuffer TX;
layout(binding = 11) uniform samplerBuffer TW;
layout(binding = 13) uniform samplerBuffer TR;
layout(binding = 14) uniform samplerBuffer TA;
layout(binding = 15) uniform samplerBuffer TB;

// The epilogue operand of slot k at (n, channels 4 c4 .. 4 c4 + 3, h, w), in storage mode: lanes
// past OC read channel OC - 1 (masked later).
#define EPI_LOAD(k, T, B, mode, n, c4, h, w)                                                       \
  ((mode) == 2 ? T4(T, tat(k, n, c4, h, w))                                                         \
               : vec4(float(B[vat(k, n, min(4 * (c4), P_OC - 1), h, w)]),                           \
                      float(B[vat(k, n, min(4 * (c4) + 1, P_OC - 1), h, w)]),                       \
                      float(B[vat(k, n, min(4 * (c4) + 2, P_OC - 1), h, w)]),                       \
                      float(B[vat(k, n, min(4 * (c4) + 3, P_OC - 1), h, w)])))
#define T4(T, i) texelFetch(T, i)

vec4 bias4(int c4) {
  if (HAS_BIAS == 0) return vec4(0);
  const int b = VOFF(3), last = P_OC - 1;
  return vec4(float(Bb[b + min(4 * c4, last)]), float(Bb[b + min(4 * c4 + 1, last)]), float(Bb[b + min(4 * c4 + 2, last)]),
              float(Bb[b + min(4 * c4 + 3, last)]));
}

// acc + bias (bias4(c4), loaded once per channel quad by the caller) through the epilogue into Y.
void store4(int n, int c4, int oh, int ow, vec4 acc) {
  vec4 v = acc;
  const float al = PF(PF_ACT).x, be = PF(PF_ACT).y;
  v = vec4(activate(ACT, v.x, al, be), activate(ACT, v.y, al, be), activate(ACT, v.z, al, be), activate(ACT, v.w, al, be));
  if (HAS_BLEND != 0)
    v = v * EPI_LOAD(5, TA, Ab, HAS_BLEND, n, c4, oh, ow) + (vec4(1.0) - v) * EPI_LOAD(6, TB, Gb, HAS_BLEND, n, c4, oh, ow);
  if (HAS_RES != 0) v += EPI_LOAD(4, TR, Rb, HAS_RES, n, c4, oh, ow);
  v = mix(vec4(0.0), v, quad_lanes(c4, P_OC));  // padding lanes = 0
  STORE4(vat4(0, n, c4, oh, ow), v);
}
