#version 450
#extension GL_GOOGLE_include_directive : require
// conv1x1 — 1x1 stride-1 unpadded convolution as a tiled GEMM: Y[n, oc, p] = sum_c W[oc, c] X[n, c, p]
// over p = h * W + w (the host checks that X and Y are flattenable over h, w). Each workgroup of
// 8 x 8 invocations computes a 32 (oc) x 32 (p) tile through shared-memory tiles of depth 16; each
// invocation a 4 x 4 register tile (oc = ty + 8 i, p = tx + 8 j). Epilogue: epilogue.glsl.
#include "common.glsl"
#include "epilogue.glsl"

// Spec 13 = 0 selects the register-only path for CPU implementations (llvmpipe runs a workgroup's
// invocations as SIMD chunks on one thread, and barriers cost a coroutine switch): each invocation of
// an 8 x 1 workgroup computes 4 oc (uniform across the workgroup) x 4 consecutive p straight from
// global memory. Workgroup id: x = p / 32, y = oc / 4, z = n.
layout(constant_id = SPEC_CONV1X1_USE_SHARED) const int USE_SHARED = 1;
layout(constant_id = SPEC_CONV1X1_DOC) const int DOC = 4;  // register path: output channels per invocation (uniform)
layout(constant_id = SPEC_CONV1X1_DPX) const int DPX = 4;  // register path: positions per invocation
#define TM 32
#define TN 32
#define TK 16
shared afp sW[TK][TM];
shared afp sX[TK][TN];

void main_direct() {
  const int C = P_C, OC = P_OC, HW = P_H * P_W, OW = P_OW;
  const int p0 = int(GLOBAL_ID.x) * DPX, oc0 = int(GROUP_ID.y) * DOC, n = int(GROUP_ID.z);
  if (p0 >= HW) return;
  const ivec4 xs = VST(1);
  const int xsh = VSH(1), xm = (1 << xsh) - 1;
  const int xbase = VOFF(1) + n * xs.x;
  const int woff = VOFF(2);
  int pj[DPX];
  [[unroll]] for (int j = 0; j < DPX; ++j) pj[j] = min(p0 + j, HW - 1) * xs.w;
  int wr[DOC];
  [[unroll]] for (int i = 0; i < DOC; ++i) wr[i] = woff + min(oc0 + i, OC - 1) * C;
  afp acc[DOC][DPX];
  [[unroll]] for (int i = 0; i < DOC; ++i) [[unroll]] for (int j = 0; j < DPX; ++j) acc[i][j] = afp(0);
  for (int c = 0; c < C; ++c) {
    const int xc = xbase + (c >> xsh) * xs.y + (c & xm);
    afp b[DPX], a[DOC];
    [[unroll]] for (int j = 0; j < DPX; ++j) b[j] = afp(Xb[xc + pj[j]]);
    [[unroll]] for (int i = 0; i < DOC; ++i) a[i] = afp(Wb[wr[i] + c]);
    [[unroll]] for (int i = 0; i < DOC; ++i) [[unroll]] for (int j = 0; j < DPX; ++j) acc[i][j] += a[i] * b[j];
  }
  [[unroll]] for (int j = 0; j < DPX; ++j) {
    const int p = p0 + j;
    if (p >= HW) continue;
    const int oh = p / OW, ow = p - oh * OW;
    [[unroll]] for (int i = 0; i < DOC; ++i)
      if (oc0 + i < OC) store_out(n, oc0 + i, oh, ow, float(acc[i][j]));
  }
}

void main() {
  if (USE_SHARED == 0) { main_direct(); return; }
  const int C = P_C, OC = P_OC, HW = P_H * P_W, OW = P_OW;
  const int tx = int(gl_LocalInvocationID.x), ty = int(gl_LocalInvocationID.y);
  const int lid = ty * 8 + tx;
  const int p0 = int(GROUP_ID.x) * TN, oc0 = int(GROUP_ID.y) * TM, n = int(GROUP_ID.z);
  const ivec4 xs = VST(1);
  const int xsh = VSH(1), xm = (1 << xsh) - 1;
  const int xbase = VOFF(1) + n * xs.x;
  const int woff = VOFF(2);
  afp acc[4][4];
  [[unroll]] for (int i = 0; i < 4; ++i) [[unroll]] for (int j = 0; j < 4; ++j) acc[i][j] = afp(0);
  for (int k0 = 0; k0 < C; k0 += TK) {
    [[unroll]] for (int r = 0; r < (TK * TM) / 64; ++r) {
      const int e = lid + 64 * r;
      const int kk = e % TK, mm = e / TK;
      const int oc = oc0 + mm, c = k0 + kk;
      sW[kk][mm] = (oc < OC && c < C) ? afp(Wb[woff + oc * C + c]) : afp(0);
    }
    [[unroll]] for (int r = 0; r < (TK * TN) / 64; ++r) {
      const int e = lid + 64 * r;
      const int pp = e % TN, kk = e / TN;
      const int p = p0 + pp, c = k0 + kk;
      sX[kk][pp] = (p < HW && c < C) ? afp(Xb[xbase + (c >> xsh) * xs.y + (c & xm) + p * xs.w]) : afp(0);
    }
    barrier();
    [[unroll]] for (int kk = 0; kk < TK; ++kk) {
      afp a[4], b[4];
      [[unroll]] for (int i = 0; i < 4; ++i) a[i] = sW[kk][ty + 8 * i];
      [[unroll]] for (int j = 0; j < 4; ++j) b[j] = sX[kk][tx + 8 * j];
      [[unroll]] for (int i = 0; i < 4; ++i) [[unroll]] for (int j = 0; j < 4; ++j) acc[i][j] += a[i] * b[j];
    }
    barrier();
  }
  [[unroll]] for (int j = 0; j < 4; ++j) {
    const int p = p0 + tx + 8 * j;
    if (p >= HW) continue;
    const int oh = p / OW, ow = p - oh * OW;
    [[unroll]] for (int i = 0; i < 4; ++i) {
      const int oc = oc0 + ty + 8 * i;
      if (oc < OC) store_out(n, oc, oh, ow, float(acc[i][j]));
    }
  }
}
