#version 450
#extension GL_GOOGLE_include_directive : require
// conv — general direct convolution (grouped, strided, dilated; 1-D as H = 1). Each invocation
// computes OCT output channels (spec 13; 1 for grouped convs) x OWT consecutive output columns
// (spec 14). The channel tile is uniform across a workgroup, so weight loads are uniform: on CPU
// implementations (one SIMD lane per invocation, divergent loads are gathers) OCT 16 x OWT 1 does 16
// FMAs per gathered input value; GPUs use 4 x 4. Global id: x = column tile, y = output row,
// z = n * ceil(OC / OCT) + channel tile.
#include "common.glsl"
#include "epilogue.glsl"
layout(constant_id = SPEC_CONV_OCT) const int OCT = 4;
layout(constant_id = SPEC_CONV_OWT) const int OWT = 4;

void main() {
  const int C = P_C, H = P_H, W = P_W, OC = P_OC, OH = P_OH, OW = P_OW, CG = P_CG, OCG = P_OCG;
  // Row and channel tile from the workgroup id (local size y = z = 1): provably uniform, so the
  // compiler keeps weight loads and row bounds checks scalar.
  const int ow0 = int(GLOBAL_ID.x) * OWT, oh = int(GROUP_ID.y);
  const int tiles = (OC + OCT - 1) / OCT;
  const int n = int(GROUP_ID.z) / tiles, oc0 = (int(GROUP_ID.z) % tiles) * OCT;
  if (ow0 >= OW || oh >= OH) return;
  const int g = oc0 / OCG;  // OCT == 1 when groups > 1, so the tile lies in one group
  afp acc[OCT][OWT];
  [[unroll]] for (int i = 0; i < OCT; ++i) [[unroll]] for (int j = 0; j < OWT; ++j) acc[i][j] = afp(0);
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
        afp xv[OWT];
        [[unroll]] for (int j = 0; j < OWT; ++j) {
          const int iw = (ow0 + j) * SW - P_PL + kw * P_DW;
          xv[j] = (iw >= 0 && iw < W) ? afp(Xb[xc + ih * xs.z + iw * xs.w]) : afp(0);
        }
        [[unroll]] for (int i = 0; i < OCT; ++i) {
          const int oc = min(oc0 + i, OC - 1);
          const afp wv = afp(Wb[woff + ((oc * CG + c) * KH + kh) * KW + kw]);
          [[unroll]] for (int j = 0; j < OWT; ++j) acc[i][j] += wv * xv[j];
        }
      }
    }
  }
  [[unroll]] for (int i = 0; i < OCT; ++i) {
    const int oc = oc0 + i;
    if (oc >= OC) continue;
    [[unroll]] for (int j = 0; j < OWT; ++j)
      if (ow0 + j < OW) store_out(n, oc, oh, ow0 + j, float(acc[i][j]));
  }
}
