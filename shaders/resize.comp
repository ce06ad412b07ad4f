#version 450
#extension GL_GOOGLE_include_directive : require
// resize — ONNX Resize on (n, c, h, w): bilinear or nearest, coordinate transformation modes.
// Spec 14 mode (0 linear, 1 nearest), 15 coordinates (0 half_pixel, 1 pytorch_half_pixel,
// 2 align_corners, 3 asymmetric), 16 nearest rounding (0 round_prefer_floor, 1 round_prefer_ceil,
// 2 floor, 3 ceil). Views: 0 Y, 1 X. pi[16] = input (N, C, H, W), pi[17] = (OH, OW, -, -),
// pf[0] = (scale_h, scale_w). Global id: x = ow, y = oh, z = n * C + c.
// Spec 17 = 1 (texel path, NC4HW4 X and Y): X read as RGBA texels (binding 10), Y written as
// 4-vectors, one channel quad per invocation; global id x = flattened (n, quad, oh, ow). Spec 17 = 2:
// the same reads, Y of any layout written element by element (e.g. the plain logits output).
#include "common.glsl"
#include "texel4.glsl"
layout(constant_id = SPEC_RESIZE_MODE) const int MODE = 0;
layout(constant_id = SPEC_RESIZE_COORD) const int COORD = 0;
layout(constant_id = SPEC_RESIZE_NEAREST) const int NEAREST = 0;
layout(constant_id = SPEC_RESIZE_TEX) const int TEX = 0;
BUF_WO(1, Yb)
BUF_RO(2, Xb)
layout(binding = 10) uniform samplerBuffer TX;

float src_coord(int o, int in_len, int out_len, float scale) {
  if (COORD == 2) return out_len == 1 ? 0.0 : float(o) * float(in_len - 1) / float(out_len - 1);
  if (COORD == 3) return float(o) / scale;
  if (COORD == 1 && out_len == 1) return 0.0;
  return (float(o) + 0.5) / scale - 0.5;
}
int nearest_index(float x, int in_len) {
  int i;
  if (NEAREST == 2) i = int(floor(x));
  else if (NEAREST == 3) i = int(ceil(x));
  else if (NEAREST == 1) i = int(floor(x + 0.5));
  else i = int(ceil(x - 0.5));
  return clamp(i, 0, in_len - 1);
}

void main_texel() {
  const int N = PI(PI_DIMS).x, C = PI(PI_DIMS).y, H = PI(PI_DIMS).z, W = PI(PI_DIMS).w, OH = PI(PI_RESIZE_OUT).x, OW = PI(PI_RESIZE_OUT).y, C4 = (C + 3) / 4;
  const int t = int(GLOBAL_ID.x);
  if (t >= N * C4 * OH * OW) return;
  const int ox = t % OW, r = t / OW, oy = r % OH, nq = r / OH, n = nq / C4, c4 = nq - n * C4;
  const float fy = src_coord(oy, H, OH, PF(PF_RESIZE_SCALE).x), fx = src_coord(ox, W, OW, PF(PF_RESIZE_SCALE).y);
  vec4 v;
  if (MODE == 1) {
    v = texelFetch(TX, tat(1, n, c4, nearest_index(fy, H), nearest_index(fx, W)));
  } else {
    const float cy = clamp(fy, 0.0, float(H - 1)), cx = clamp(fx, 0.0, float(W - 1));
    const int y0 = int(floor(cy)), x0 = int(floor(cx));
    const int y1 = min(y0 + 1, H - 1), x1 = min(x0 + 1, W - 1);
    const float ly = cy - float(y0), lx = cx - float(x0);
    const vec4 v00 = texelFetch(TX, tat(1, n, c4, y0, x0)), v01 = texelFetch(TX, tat(1, n, c4, y0, x1));
    const vec4 v10 = texelFetch(TX, tat(1, n, c4, y1, x0)), v11 = texelFetch(TX, tat(1, n, c4, y1, x1));
    v = (1.0 - ly) * ((1.0 - lx) * v00 + lx * v01) + ly * ((1.0 - lx) * v10 + lx * v11);
  }
  if (TEX == 2) {  // Y of any layout: element stores of the real lanes
    [[unroll]] for (int l = 0; l < 4; ++l)
      if (4 * c4 + l < C) Yb[vat(0, n, 4 * c4 + l, oy, ox)] = sfp(v[l]);
    return;
  }
  STORE4(vat4(0, n, c4, oy, ox), mix(vec4(0), v, quad_lanes(c4, C)));
}

void main() {
  if (TEX != 0) { main_texel(); return; }
  const int C = PI(PI_DIMS).y, H = PI(PI_DIMS).z, W = PI(PI_DIMS).w, OH = PI(PI_RESIZE_OUT).x, OW = PI(PI_RESIZE_OUT).y;
  const int ox = int(GLOBAL_ID.x), oy = int(GROUP_ID.y);  // local y = z = 1
  const int nc = int(GROUP_ID.z), n = nc / C, c = nc - n * C;
  if (ox >= OW || oy >= OH) return;
  const float fy = src_coord(oy, H, OH, PF(PF_RESIZE_SCALE).x), fx = src_coord(ox, W, OW, PF(PF_RESIZE_SCALE).y);
  if (MODE == 1) {
    Yb[vat(0, n, c, oy, ox)] = Xb[vat(1, n, c, nearest_index(fy, H), nearest_index(fx, W))];
    return;
  }
  const float cy = clamp(fy, 0.0, float(H - 1)), cx = clamp(fx, 0.0, float(W - 1));
  const int y0 = int(floor(cy)), x0 = int(floor(cx));
  const int y1 = min(y0 + 1, H - 1), x1 = min(x0 + 1, W - 1);
  const float ly = cy - float(y0), lx = cx - float(x0);
  const float v00 = float(Xb[vat(1, n, c, y0, x0)]), v01 = float(Xb[vat(1, n, c, y0, x1)]);
  const float v10 = float(Xb[vat(1, n, c, y1, x0)]), v11 = float(Xb[vat(1, n, c, y1, x1)]);
  Yb[vat(0, n, c, oy, ox)] = sfp((1.0 - ly) * ((1.0 - lx) * v00 + lx * v01) + ly * ((1.0 - lx) * v10 + lx * v11));
}
