// FMA peak at the AVX2 level (compiled with -mavx2 -mfma only).
#include <immintrin.h>

#include <cstdint>

namespace vilrt::bench::detail {

// 12 independent accumulator chains in ymm registers (of 16), the inner loop fully unrolled so they
// stay in registers (see peak_avx512.cpp).
float fma_loop_avx2(int64_t iters) {
  constexpr int kChains = 12;
  __m256 a[kChains];
#pragma GCC unroll 12
  for (int i = 0; i < kChains; ++i) a[i] = _mm256_set1_ps(float(i) * 1e-3f);
  const __m256 m = _mm256_set1_ps(0.999999f), c = _mm256_set1_ps(1e-7f);
  for (int64_t it = 0; it < iters; ++it) {
#pragma GCC unroll 12
    for (int i = 0; i < kChains; ++i) a[i] = _mm256_fmadd_ps(a[i], m, c);
  }
#pragma GCC unroll 12
  for (int i = 1; i < kChains; ++i) a[0] = _mm256_add_ps(a[0], a[i]);
  alignas(32) float t[8];
  _mm256_store_ps(t, a[0]);
  return t[0] + t[1] + t[2] + t[3] + t[4] + t[5] + t[6] + t[7];
}

}  // namespace vilrt::bench::detail
