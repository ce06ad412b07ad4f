// The CPU kernels at ISA level 'avx2' (compiled with this level's -m flags only; see CMakeLists.txt).
#define VILRT_CPU_ISA_AVX2 1
#include "kernels_impl.h"

namespace vilrt::cpu {

const KernelTable& kernel_table_avx2() {
  static const KernelTable t = VILRT_KERNEL_TABLE(rt::CpuIsa::Avx2);
  return t;
}

}  // namespace vilrt::cpu
