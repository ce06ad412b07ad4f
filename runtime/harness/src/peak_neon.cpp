// FMA peak at the NEON level (aarch64 only; ASIMD is the armv8-a baseline, no extra flags):
// 16 independent float32x4_t FMA chains, enough to cover 2 pipes x 4-cycle latency.
#include <arm_neon.h>

#include <cstdint>

namespace vilrt::bench::detail {

float fma_loop_neon(int64_t iters) {
  float32x4_t a[16];
  for (int i = 0; i < 16; ++i) a[i] = vdupq_n_f32(float(i) * 1e-3f);
  const float32x4_t m = vdupq_n_f32(0.999999f), c = vdupq_n_f32(1e-7f);
  for (int64_t it = 0; it < iters; ++it)
    for (int i = 0; i < 16; ++i) a[i] = vfmaq_f32(c, a[i], m);
  float32x4_t s = a[0];
  for (int i = 1; i < 16; ++i) s = vaddq_f32(s, a[i]);
  return vaddvq_f32(s);
}

}  // namespace vilrt::bench::detail
