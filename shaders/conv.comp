#version 450
#extension GL_GOOGLE_include_directive : require
// conv — general direct convolution (grouped, strided, dilated; 1-D as H = 1). Each invocation
// computes OCT output channels (spec 13: 4, or 1 for grouped convs) x 4 consecutive output columns.
// Global id: x = column quad, y = output row, z = n * ceil(OC / OCT) + channel tile.
#include "common.glsl"
#include "epilogue.glsl"
layout(constant_id = 13) const int OCT = 4;

void main() {
  const int C = P_C, H = P_H, W = P_W, OC = P_OC, OH = P_OH, OW = P_OW, CG = P_CG, OCG = P_OCG;
  const int ow0 = int(gl_GlobalInvocationID.x) * 4, oh = int(gl_GlobalInvocationID.y);
  const int tiles = (OC + OCT - 1) / OCT;
  const int n = int(gl_GlobalInvocationID.z) / tiles, oc0 = (int(gl_GlobalInvocationID.z) % tiles) * OCT;
  if (ow0 >= OW || oh >= OH) return;
  const int g = oc0 / OCG;  // OCT == 1 when groups > 1, so the tile lies in one group
  afp acc[OCT][4];
  [[unroll]] for (int i = 0; i < OCT; ++i) [[unroll]] for (int j = 0; j < 4; ++j) acc[i][j] = afp(0);
  const ivec4 xs = VST(1);
  const int xsh = VSH(1), xm = (1 << xsh) - 1;
  const int woff = VOFF(2);
  for (int c = 0; c < CG; ++c) {
    const int ic = g * CG + c;
    const int xc = VOFF(1) + n * xs.x + (ic >> xsh) * xs.y + (ic & xm);
    [[unroll]] for (int kh = 0; kh < KH; ++kh) {
      const int ih = oh * SH - P_PT + kh * P_DH;
      if (ih < 0 || ih >= H) continue;
      [[unroll]] for (int kw = 0; kw < KW; ++kw) {
        afp xv[4];
        [[unroll]] for (int j = 0; j < 4; ++j) {
          const int iw = (ow0 + j) * SW - P_PL + kw * P_DW;
          xv[j] = (iw >= 0 && iw < W) ? afp(Xb[xc + ih * xs.z + iw * xs.w]) : afp(0);
        }
        [[unroll]] for (int i = 0; i < OCT; ++i) {
          const int oc = min(oc0 + i, OC - 1);
          const afp wv = afp(Wb[woff + ((oc * CG + c) * KH + kh) * KW + kw]);
          [[unroll]] for (int j = 0; j < 4; ++j) acc[i][j] += wv * xv[j];
        }
      }
    }
  }
  [[unroll]] for (int i = 0; i < OCT; ++i) {
    const int oc = oc0 + i;
    if (oc >= OC) continue;
    [[unroll]] for (int j = 0; j < 4; ++j)
      if (ow0 + j < OW) store_out(n, oc, oh, ow0 + j, float(acc[i][j]));
  }
}
