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
  // the im2col panel or the row path's window, whichever is larger
  const int64_t cin_g = d.cin / d.groups;
  return cin_g * d.kh * std::max<int64_t>(d.kw * t.conv_nt, conv_window_width(t.conv_nt, t.vec, d)) + 64;
}
int64_t winograd_scratch_floats(const KernelTable& t, const ConvDesc& d) {
  const int64_t nt = t.conv_nt, mr = t.conv_mr;
  return 36 * d.cin * nt + 36 * kWinogradGroup * mr * nt + 16 * nt + 36 * nt + 4 * nt + 3 * t.vec + 64 + 64;
}
bool winograd_eligible(const ConvDesc& d) {
  return d.groups == 1 && d.kh == 3 && d.kw == 3 && d.sh == 1 && d.sw == 1 && d.dh == 1 && d.dw == 1 &&
         d.cin >= kWinogradMinChannels && d.cout >= kWinogradMinChannels && ((d.oh + 3) / 4) * ((d.ow + 3) / 4) >= kWinogradMinTiles;
}
std::vector<float> pack_winograd(const float* w, int64_t cout, int64_t cin, int mr) {
  static constexpr double G[6][3] = {{1.0 / 4, 0, 0},          {-1.0 / 6, -1.0 / 6, -1.0 / 6}, {-1.0 / 6, 1.0 / 6, -1.0 / 6},
                                     {1.0 / 24, 1.0 / 12, 1.0 / 6}, {1.0 / 24, -1.0 / 12, 1.0 / 6}, {0, 0, 1}};
  const int64_t cb = (cout + mr - 1) / mr;
  std::vector<float> u(size_t(36 * cb * cin * mr), 0.f);
  for (int64_t co = 0; co < cout; ++co)
    for (int64_t ci = 0; ci < cin; ++ci) {
      const float* g = w + (co * cin + ci) * 9;
      double tmp[6][3];
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 3; ++j) tmp[i][j] = G[i][0] * g[0 * 3 + j] + G[i][1] * g[1 * 3 + j] + G[i][2] * g[2 * 3 + j];
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) {
          const double v = tmp[i][0] * G[j][0] + tmp[i][1] * G[j][1] + tmp[i][2] * G[j][2];
          u[size_t((((i * 6 + j) * cb + co / mr) * cin + ci) * mr + co % mr)] = float(v);
        }
    }
  return u;
}
int64_t conv_bf16_scratch_floats(const KernelTable& t, const ConvDesc& d) {
  const int64_t k = (d.cin / d.groups) * d.kh * d.kw;
  if (conv_rowmode(d, t.conv_nt))  // the window of BF16 channel pairs: one float per pair
    return (d.cin / d.groups + 1) / 2 * d.kh * conv_window_width(t.conv_nt, t.vec, d) + 128;
  return (k + 1) * t.conv_nt + (k + 1) / 2 * t.conv_nt + 128;
}
uint16_t float_to_bf16(float f) {
  uint32_t x;
  std::memcpy(&x, &f, 4);
  if ((x & 0x7FFFFFFFu) > 0x7F800000u) return uint16_t((x >> 16) | 0x40u);  // NaN stays NaN
  x += 0x7FFFu + ((x >> 16) & 1u);
  return uint16_t(x >> 16);
}
int64_t pw_dw_scratch_floats(const KernelTable& t, const ConvDesc& pw, const ConvDesc& dw, bool project) {
  const int64_t win = pw_dw_window_floats(t.conv_nt, t.vec, pw);
  const PwDwGeometry g = pw_dw_geometry(t.conv_mr, pw, dw, project, win);
  return (g.group * t.conv_mr * (g.rows * pw.ow + (project ? g.band_rows * dw.ow : 0)) + 15) / 16 * 16 + win + 64;
}
int64_t resize_scratch_floats(int64_t w, int64_t ow) { return w + ow + 128; }
int64_t se_scratch_floats(int64_t c, int64_t s) { return 2 * c + s + 64; }
int64_t eca_scratch_floats(int64_t c) { return 2 * c + 64; }
int64_t ca_scratch_floats(int64_t c, int64_t h, int64_t w, int64_t m) { return (2 * c + m) * (h + w) + 64; }
int64_t gqa_scratch_floats(int64_t d, int64_t n, int threads) { return n + 2 * threads + d + 64; }

}  // namespace vilrt::cpu
