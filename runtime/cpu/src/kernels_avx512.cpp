// The CPU kernels at ISA level 'avx512' (compiled with this level's -m flags only; see CMakeLists.txt).
#define VILRT_CPU_ISA_AVX512 1
#include "kernels_impl.h"

namespace vilrt::cpu {

const KernelTable& kernel_table_avx512() {
  static const KernelTable t = VILRT_KERNEL_TABLE(rt::CpuIsa::Avx512);
  return t;
}

}  // namespace vilrt::cpu
