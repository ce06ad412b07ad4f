#version 450
#extension GL_GOOGLE_include_directive : require
// matmul — batched Y[b, i, j] = alpha sum_k A[b, i, k] B[b, k, j] + beta C[i, j] (Gemm with
// transposes as strides; MatMul with broadcast batch strides), FP32 accumulation. Views: 0 Y
// (0, b, i, j), 1 A (0, b, i, k), 2 B (0, b, k, j), 3 C (0, 0, i, j), 4 P (f32 partials, flat
// [chunk][b][i][j]). pi[16] = (batch, M, N, K), pi[17].x = has C, pi[18] = (K chunk, chunks),
// pf[0] = (alpha, beta). Global id: x = j, y = i, z = b (pass 1: chunk * batch + b).
// Spec 14 (pass): 0 the whole K in one invocation (K <= kMaxInvocationLoop); 1 partial sums over one
// K chunk each into P; 2 the sum of the chunks' partials, then alpha / C. (A CPU implementation ends
// an invocation after 65,535 loop iterations: a long K runs as passes 1 + 2.)
#include "common.glsl"
layout(constant_id = SPEC_MATMUL_PASS) const int PASS = 0;
BUF_WO(1, Yb)
BUF_RO(2, Ab)
BUF_RO(3, Bb)
BUF_RO(4, Cb)
BUF_F32_RW(5, Pf)

void main() {
  const int batch = PI(PI_MATMUL_SHAPE).x, M = PI(PI_MATMUL_SHAPE).y, N = PI(PI_MATMUL_SHAPE).z, K = PI(PI_MATMUL_SHAPE).w;
  const int KC = PI(PI_MATMUL_SPLIT).x, chunks = PI(PI_MATMUL_SPLIT).y;
  const int j = int(GLOBAL_ID.x), i = int(GLOBAL_ID.y), z = int(GLOBAL_ID.z);
  if (i >= M || j >= N) return;
  float acc = 0.0;
  if (PASS == 1) {
    const int chunk = z / batch, b = z - chunk * batch, k0 = chunk * KC, k1 = min(K, k0 + KC);
    for (int k = k0; k < k1; ++k) acc += float(Ab[vat(1, 0, b, i, k)]) * float(Bb[vat(2, 0, b, k, j)]);
    Pf[VOFF(4) + ((chunk * batch + b) * M + i) * N + j] = acc;
    return;
  }
  const int b = z;
  if (PASS == 2) {
    for (int c = 0; c < chunks; ++c) acc += Pf[VOFF(4) + ((c * batch + b) * M + i) * N + j];
  } else {
    for (int k = 0; k < K; ++k) acc += float(Ab[vat(1, 0, b, i, k)]) * float(Bb[vat(2, 0, b, k, j)]);
  }
  float r = PF(PF_GEMM).x * acc;
  if (PI(PI_MATMUL_HAS_C).x != 0) r += PF(PF_GEMM).y * float(Cb[vat(3, 0, 0, i, j)]);
  Yb[vat(0, 0, b, i, j)] = sfp(r);
}
