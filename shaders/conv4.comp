#version 450
#extension GL_GOOGLE_include_directive : require
// conv4 — convolution (groups = 1) over NC4HW4 tensors read as RGBA texels: one texel fetch brings
// the 4 channels of a pixel (on CPU implementations a storage-buffer load is a loop over the
// invocations of a SIMD chunk; a texel fetch is one vector gather). Weights are ConvTexel-packed
// (kernels.h): for an output quad o4, input quad c4 and tap (kh, kw), 4 texels hold the 4 output
// channels for each of the 4 input lanes. Each invocation computes NPX consecutive output columns x
// NOC4 output quads; the row segment of input texels a tap row needs is fetched once and reused by
// every kw (stride and dilation permitting). Global id: x = (output row, column tile) flattened,
// or with FLAT = 1 (1x1, stride 1, no padding, X flat over h, w) a tile of NPX flat pixels;
// z = n * ceil(OC4 / NOC4) + output-quad tile.
#include "common.glsl"
#include "epilogue4.glsl"
layout(constant_id = SPEC_TEXEL_NPX) const int NPX = 8;
layout(constant_id = SPEC_CONV4_NOC4) const int NOC4 = 2;
layout(constant_id = SPEC_CONV4_FLAT) const int FLAT = 0;
layout(constant_id = SPEC_DILATION_W) const int DILW = 1;
const int SEG = (NPX - 1) * SW + (KW - 1) * DILW + 1;  // input columns one tap row touches

// One tap row kh of input quad c4: fetch the row segment once, then every kw x output quad x column.
void tap_row(int c4, int kh, int xc, bvec4 lanes, int p0, int oh, int ow0, inout vec4 acc[NOC4][NPX]) {
  const int H = P_H, W = P_W, OH = P_OH, OW = P_OW, C4 = (P_C + 3) / 4, OC4 = (P_OC + 3) / 4, KK = KH * KW;
  const ivec4 xs = TST(1);
  const int wb = TOFF(2);
  const int tiles = (OC4 + NOC4 - 1) / NOC4;
  const int o0 = (int(GROUP_ID.z) % tiles) * NOC4;
  vec4 seg[SEG];
  if (FLAT != 0) {
    const int HW = OH * OW;
    [[unroll]] for (int j = 0; j < NPX; ++j) seg[j] = mix(vec4(0), texelFetch(TX, xc + min(p0 + j, HW - 1) * xs.w), lanes);
  } else {
    const int ih = oh * SH - P_PT + kh * P_DH;
    const bool rowok = ih >= 0 && ih < H;
    const int xr = xc + clamp(ih, 0, H - 1) * xs.z;
    const int iw0 = ow0 * SW - P_PL;
    [[unroll]] for (int s = 0; s < SEG; ++s) {
      const int iw = iw0 + s;
      const bool ok = rowok && iw >= 0 && iw < W;
      seg[s] = mix(vec4(0), texelFetch(TX, xr + clamp(iw, 0, W - 1) * xs.w), ok ? lanes : bvec4(false));
    }
  }
  [[unroll]] for (int kw = 0; kw < KW; ++kw) {
    [[unroll]] for (int i = 0; i < NOC4; ++i) {
      const int wt = wb + ((min(o0 + i, OC4 - 1) * C4 + c4) * KK + kh * KW + kw) * 4;
      const vec4 w0 = texelFetch(TW, wt), w1 = texelFetch(TW, wt + 1), w2 = texelFetch(TW, wt + 2), w3 = texelFetch(TW, wt + 3);
      [[unroll]] for (int j = 0; j < NPX; ++j) {
        const vec4 x = seg[j * SW + kw * DILW];
        acc[i][j] += w0 * x.x + w1 * x.y + w2 * x.z + w3 * x.w;
      }
    }
  }
}

void main() {
  const int C = P_C, H = P_H, W = P_W, OC = P_OC, OH = P_OH, OW = P_OW;
  const int C4 = (C + 3) / 4, OC4 = (OC + 3) / 4;
  const int tiles = (OC4 + NOC4 - 1) / NOC4;
  const int n = int(GROUP_ID.z) / tiles, o0 = (int(GROUP_ID.z) % tiles) * NOC4;
  const int t = int(GLOBAL_ID.x);
  int oh, ow0, p0;
  if (FLAT != 0) {
    p0 = t * NPX;
    if (p0 >= OH * OW) return;
    oh = 0;
    ow0 = 0;
  } else {
    const int owt = (OW + NPX - 1) / NPX;
    oh = t / owt;
    ow0 = (t - oh * owt) * NPX;
    if (oh >= OH) return;
    p0 = 0;
  }
  const ivec4 xs = TST(1);
  const int xb = TOFF(1) + n * xs.x;
  const int wb = TOFF(2);
  const int KK = KH * KW;
  const bvec4 tail = lessThan(ivec4(4 * (C4 - 1)) + ivec4(0, 1, 2, 3), ivec4(C));  // valid lanes of the last quad
  vec4 acc[NOC4][NPX];
  [[unroll]] for (int i = 0; i < NOC4; ++i) [[unroll]] for (int j = 0; j < NPX; ++j) acc[i][j] = vec4(0);
  for (int c4 = 0; c4 < C4; ++c4) {
    const bvec4 lanes = c4 == C4 - 1 ? tail : bvec4(true);
    const int xc = xb + c4 * xs.y;
    if (KH == 1) {
      tap_row(c4, 0, xc, lanes, p0, oh, ow0, acc);
    } else {
      [[dont_unroll]] for (int kh = 0; kh < KH; ++kh)  // a runtime loop: JIT time grows with fetch sites
        tap_row(c4, kh, xc, lanes, p0, oh, ow0, acc);
    }
  }
  [[unroll]] for (int i = 0; i < NOC4; ++i) {
    const int c4 = o0 + i;
    if (c4 >= OC4) continue;
    const vec4 b = bias4(c4);
    [[unroll]] for (int j = 0; j < NPX; ++j) {
      if (FLAT != 0) {
        const int p = p0 + j;
        if (p >= OH * OW) continue;
        const int h = p / OW;
        store4(n, c4, h, p - h * OW, acc[i][j] + b);
      } else {
        if (ow0 + j >= OW) continue;
        store4(n, c4, oh, ow0 + j, acc[i][j] + b);
      }
    }
  }
}
