// The CPU kernels at ISA level 'neon-fp16' (aarch64 only; compiled with this level's -march flags, see
// CMakeLists.txt). The vector type is simd_neon.h's V.
#define VILRT_CPU_ISA_NEON 1
#include "kernels_impl.h"

namespace vilrt::cpu {

const KernelTable& kernel_table_neon_fp16() {
  static const KernelTable t = VILRT_KERNEL_TABLE(rt::CpuIsa::NeonFp16);
  return t;
}

}  // namespace vilrt::cpu
