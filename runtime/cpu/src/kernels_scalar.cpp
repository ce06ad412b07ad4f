// The CPU kernels at ISA level 'scalar' (compiled with this level's -m flags only; see CMakeLists.txt).
#define VILRT_CPU_ISA_SCALAR 1  // portable: no vector intrinsics
#include "kernels_impl.h"

namespace vilrt::cpu {

const KernelTable& kernel_table_scalar() {
  static const KernelTable t = VILRT_KERNEL_TABLE(rt::CpuIsa::Scalar);
  return t;
}

}  // namespace vilrt::cpu
