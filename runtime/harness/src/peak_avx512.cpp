// FMA peak at the AVX-512 level (compiled with -mavx512f -mfma only).
#include <immintrin.h>

#include <cstdint>

namespace vilrt::bench::detail {

// kPeakChainsAvx512 (16) independent accumulator chains, each its own zmm register: enough to cover
// FMA latency (4) x throughput (2 per cycle) on current cores. The inner loop is fully unrolled so
// the accumulators never leave registers (an array the compiler does not unroll lives in memory,
// and store-to-load forwarding then halves the rate); check with objdump -d.
float fma_loop_avx512(int64_t iters) {
  constexpr int kChains = 16;
  __m512 a[kChains];
#pragma GCC unroll 16
  for (int i = 0; i < kChains; ++i) a[i] = _mm512_set1_ps(float(i) * 1e-3f);
  const __m512 m = _mm512_set1_ps(0.999999f), c = _mm512_set1_ps(1e-7f);
  for (int64_t it = 0; it < iters; ++it) {
#pragma GCC unroll 16
    for (int i = 0; i < kChains; ++i) a[i] = _mm512_fmadd_ps(a[i], m, c);
  }
#pragma GCC unroll 16
  for (int i = 1; i < kChains; ++i) a[0] = _mm512_add_ps(a[0], a[i]);
  return _mm512_reduce_add_ps(a[0]);
}

}  // namespace vilrt::bench::detail
