// ISA selection of the kernel table and the scratch-size helpers (portable code).
#include <algorithm>
#include <cstring>

#include "vilrt/cpu/kernels.h"
#include "vilrt/error.h"

namespace vilrt::cpu {

const KernelTable& kernel_table(rt::CpuIsa isa) {
  switch (isa) {
#if defined(__x86_64__)
    case rt::CpuIsa::Avx512: return kernel_table_avx512();
    case rt::CpuIsa::Avx2: return kernel_table_avx2();
#elif defined(__aarch64__)
    case rt::CpuIsa::NeonFp16: return kernel_table_neon_fp16();
    case rt::CpuIsa::Neon: return kernel_table_neon();
#endif
    case rt::CpuIsa::Scalar: return kernel_table_scalar();
    case rt::CpuIsa::Auto: fail(ErrorCategory::Internal, "kernel_table: resolve CpuIsa::Auto with select_isa first");
    default: break;
  }
  fail(ErrorCategory::Internal, "kernel_table: level '{}' is not built for this architecture", rt::to_string(isa));
}

#if !defined(__x86_64__)
ConvFn conv_gemm_bf16_avx512() { return nullptr; }  // ops.cpp only asks at level avx512
#endif

int64_t conv_scratch_floats(const KernelTable& t, const ConvDesc& d) {
  return (d.cin / d.groups) * d.kh * d.kw * t.conv_nt + 64;
}
int64_t conv_bf16_scratch_floats(const KernelTable& t, const ConvDesc& d) {
  const int64_t k = (d.cin / d.groups) * d.kh * d.kw;
  return (k + 1) * t.conv_nt + (k + 1) / 2 * t.conv_nt + 128;
}
uint16_t float_to_bf16(float f) {
  uint32_t x;
  std::memcpy(&x, &f, 4);
  if ((x & 0x7FFFFFFFu) > 0x7F800000u) return uint16_t((x >> 16) | 0x40u);  // NaN stays NaN
  x += 0x7FFFu + ((x >> 16) & 1u);
  return uint16_t(x >> 16);
}
int64_t pw_dw_scratch_floats(const KernelTable& t, const ConvDesc& pw, const ConvDesc& dw) {
  const int64_t rb = dw.sh == 1 ? 4 : 2, rows = (rb - 1) * dw.sh + dw.kh;
  const int64_t cb = (pw.cout + t.conv_mr - 1) / t.conv_mr;
  const int64_t g = std::clamp<int64_t>(384 * 1024 / 4 / (t.conv_mr * rows * pw.w), 1, cb);
  return g * t.conv_mr * rows * pw.w + 64;
}
int64_t resize_scratch_floats(int64_t w, int64_t ow) { return w + ow + 96; }
int64_t se_scratch_floats(int64_t c, int64_t s) { return 2 * c + s + 64; }
int64_t eca_scratch_floats(int64_t c) { return 2 * c + 64; }
int64_t ca_scratch_floats(int64_t c, int64_t h, int64_t w, int64_t m) { return (2 * c + m) * (h + w) + 64; }
int64_t gqa_scratch_floats(int64_t d, int64_t n, int threads) { return n + 2 * threads + d + 64; }

}  // namespace vilrt::cpu
