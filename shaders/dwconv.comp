#version 450
#extension GL_GOOGLE_include_directive : require
// dwconv — depthwise k x k convolution (groups = C = OC), any stride/dilation; kernel size and
// stride are spec constants (3/5/7, 1/2 in LiteViLNet). Each invocation computes 4 consecutive
// output columns of one channel. Global id: x = column quad, y = output row, z = n * C + c.
#include "common.glsl"
#include "epilogue.glsl"

void main() {
  const int C = P_C, H = P_H, W = P_W, OH = P_OH, OW = P_OW;
  const int ow0 = int(GLOBAL_ID.x) * 4, oh = int(GROUP_ID.y);  // local y = z = 1
  const int n = int(GROUP_ID.z) / C, c = int(GROUP_ID.z) % C;
  if (ow0 >= OW || oh >= OH) return;
  const ivec4 xs = VST(1);
  const int xsh = VSH(1);
  const int xc = VOFF(1) + n * xs.x + (c >> xsh) * xs.y + (c & ((1 << xsh) - 1));
  const int wc = VOFF(2) + c * KH * KW;
  afp acc[4];
  [[unroll]] for (int j = 0; j < 4; ++j) acc[j] = afp(0);
  [[unroll]] for (int kh = 0; kh < KH; ++kh) {
    const int ih = oh * SH - P_PT + kh * P_DH;
    if (ih < 0 || ih >= H) continue;
    [[unroll]] for (int kw = 0; kw < KW; ++kw) {
      const afp wv = afp(Wb[wc + kh * KW + kw]);
      [[unroll]] for (int j = 0; j < 4; ++j) {
        const int iw = (ow0 + j) * SW - P_PL + kw * P_DW;
        if (iw >= 0 && iw < W) acc[j] += wv * afp(Xb[xc + ih * xs.z + iw * xs.w]);
      }
    }
  }
  [[unroll]] for (int j = 0; j < 4; ++j)
    if (ow0 + j < OW) store_out(n, c, oh, ow0 + j, float(acc[j]));
}
