#version 450
#extension GL_GOOGLE_include_directive : require
// matmul — batched Y[b, i, j] = alpha sum_k A[b, i, k] B[b, k, j] + beta C[i, j] (Gemm with
// transposes as strides; MatMul with broadcast batch strides), FP32 accumulation. Views: 0 Y
// (0, b, i, j), 1 A (0, b, i, k), 2 B (0, b, k, j), 3 C (0, 0, i, j). pi[16] = (batch, M, N, K),
// pi[17].x = has C, pf[0] = (alpha, beta). Global id: x = j, y = i, z = b.
#include "common.glsl"
BUF_WO(1, Yb)
BUF_RO(2, Ab)
BUF_RO(3, Bb)
BUF_RO(4, Cb)

void main() {
  const int M = PI(PI_MATMUL_SHAPE).y, N = PI(PI_MATMUL_SHAPE).z, K = PI(PI_MATMUL_SHAPE).w;
  const int j = int(gl_GlobalInvocationID.x), i = int(gl_GlobalInvocationID.y), b = int(gl_GlobalInvocationID.z);
  if (i >= M || j >= N) return;
  float acc = 0.0;
  for (int k = 0; k < K; ++k) acc += float(Ab[vat(1, 0, b, i, k)]) * float(Bb[vat(2, 0, b, k, j)]);
  float r = PF(PF_GEMM).x * acc;
  if (PI(PI_MATMUL_HAS_C).x != 0) r += PF(PF_GEMM).y * float(Cb[vat(3, 0, 0, i, j)]);
  Yb[vat(0, 0, b, i, j)] = sfp(r);
}
