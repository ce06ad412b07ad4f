// The CPU kernels at ISA level 'neon' (aarch64 only; compiled with this level's -march flags, see
// CMakeLists.txt). The vector type is simd_neon.h's V.
#define VILRT_CPU_ISA_NEON 1
#include "kernels_impl.h"

namespace vilrt::cpu {

const KernelTable& kernel_table_neon() {
  static const KernelTable t = VILRT_KERNEL_TABLE(rt::CpuIsa::Neon);
  return t;
}

}  // namespace vilrt::cpu
