// vilrt/cpu/isa.h — what the CPU supports and which kernel level runs (runtime dispatch).
// Thread-safety: pure queries (x86: cpuid via __builtin_cpu_supports; aarch64: getauxval(AT_HWCAP)). Failure: select_isa throws
// Error(Device) when a forced level is not supported by this CPU.
#pragma once

#include <string>

#include "vilrt/runtime/backend.h"

namespace vilrt::cpu {

struct CpuFeatures {
  bool avx2 = false, fma = false, f16c = false;
  bool avx512f = false, avx512bw = false, avx512vl = false, avx512dq = false, avx512bf16 = false;
  // aarch64 (HWCAP_ASIMD, HWCAP_ASIMDHP: FP16 vector arithmetic, HWCAP_ASIMDDP: dot product)
  bool asimd = false, asimdhp = false, asimddp = false;
  std::string model;  // "AMD EPYC ..." from /proc/cpuinfo, read once at load (not on the hot path)
  int cores = 1;      // hardware threads reported by the OS
};

const CpuFeatures& cpu_features();
bool isa_supported(rt::CpuIsa isa);
rt::CpuIsa best_isa();
// Auto -> best_isa(); a forced level must be supported.
rt::CpuIsa select_isa(rt::CpuIsa requested);

}  // namespace vilrt::cpu
