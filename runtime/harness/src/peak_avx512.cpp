// FMA peak at the AVX-512 level (compiled with -mavx512f -mfma only).
#include <immintrin.h>

#include <cstdint>

namespace vilrt::bench::detail {

// 24 independent accumulator chains: enough to cover FMA latency x throughput on current cores.
float fma_loop_avx512(int64_t iters) {
  __m512 a[24];
  for (int i = 0; i < 24; ++i) a[i] = _mm512_set1_ps(float(i) * 1e-3f);
  const __m512 m = _mm512_set1_ps(0.999999f), c = _mm512_set1_ps(1e-7f);
  for (int64_t it = 0; it < iters; ++it)
    for (int i = 0; i < 24; ++i) a[i] = _mm512_fmadd_ps(a[i], m, c);
  __m512 s = a[0];
  for (int i = 1; i < 24; ++i) s = _mm512_add_ps(s, a[i]);
  return _mm512_reduce_add_ps(s);
}

}  // namespace vilrt::bench::detail
