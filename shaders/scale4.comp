#version 450
#extension GL_GOOGLE_include_directive : require
// scale4 — y = x * s over NC4HW4 tensors read as RGBA texels, NPX consecutive pixels of one channel
// quad per invocation. Spec 14 = 0: s per channel from S (f32, [N, C]: ECA / SE apply); 1: the
// Coordinate-Attention product a_w[w] * a_h[h] from maps A (f32 texels, [N][C4][H + W] of 4 lanes,
// rows first). Views: 0 Y (storage, written as 4-vectors), 1 X (texel binding 10), 2 S (storage)
// or A (texel binding 11). pi[16] = (N, C, H, W). Global id x = flattened (n, quad, h, column tile).
#include "common.glsl"
#include "texel4.glsl"
layout(constant_id = SPEC_TEXEL_NPX) const int NPX = 8;
layout(constant_id = SPEC_SCALE_MODE) const int MODE = 0;
BUF_F32_RO(3, Sb)
layout(binding = 10) uniform samplerBuffer TX;
layout(binding = 11) uniform samplerBuffer TA;

void main() {
  const int N = PI(PI_DIMS).x, C = PI(PI_DIMS).y, H = PI(PI_DIMS).z, W = PI(PI_DIMS).w, C4 = (C + 3) / 4;
  const int WT = (W + NPX - 1) / NPX;
  const int t = int(GLOBAL_ID.x);
  if (t >= N * C4 * H * WT) return;
  const int wt = t % WT, r = t / WT, h = r % H, nq = r / H, n = nq / C4, c4 = nq - n * C4;
  const int w0 = wt * NPX;
  const bvec4 lanes = quad_lanes(c4, C);
  vec4 s = vec4(1);
  int abase = 0;
  if (MODE == 0) {
    const int so = VOFF(2) + n * C + 4 * c4;
    s = vec4(Sb[so], Sb[min(so + 1, VOFF(2) + n * C + C - 1)], Sb[min(so + 2, VOFF(2) + n * C + C - 1)],
             Sb[min(so + 3, VOFF(2) + n * C + C - 1)]);
  } else {
    abase = TOFF(2) + (n * C4 + c4) * (H + W);
    s = texelFetch(TA, abase + h);
  }
  [[unroll]] for (int j = 0; j < NPX; ++j) {
    const int w = w0 + j;
    if (w >= W) break;
    vec4 v = texelFetch(TX, tat(1, n, c4, h, w)) * s;
    if (MODE != 0) v *= texelFetch(TA, abase + H + w);
    STORE4(vat4(0, n, c4, h, w), mix(vec4(0), v, lanes));
  }
}
