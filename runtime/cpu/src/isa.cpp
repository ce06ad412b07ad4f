#include "vilrt/cpu/isa.h"

#include <fstream>
#include <thread>

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif

#include "vilrt/error.h"

#if defined(__aarch64__)
#include <asm/hwcap.h>
#include <sys/auxv.h>
#endif

namespace vilrt::cpu {

const CpuFeatures& cpu_features() {
  static const CpuFeatures f = [] {
    CpuFeatures c;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_cpu_init();
    c.avx2 = __builtin_cpu_supports("avx2");
    c.fma = __builtin_cpu_supports("fma");
    unsigned a = 0, b = 0, cx = 0, d = 0;  // f16c: CPUID.1:ECX bit 29 (clang < 15 has no "f16c" for __builtin_cpu_supports)
    c.f16c = __get_cpuid(1, &a, &b, &cx, &d) && (cx & bit_F16C);
    c.avx512f = __builtin_cpu_supports("avx512f");
    c.avx512bw = __builtin_cpu_supports("avx512bw");
    c.avx512vl = __builtin_cpu_supports("avx512vl");
    c.avx512dq = __builtin_cpu_supports("avx512dq");
    c.avx512bf16 = __builtin_cpu_supports("avx512bf16");
#elif defined(__aarch64__)
    const unsigned long hw = getauxval(AT_HWCAP);
    c.asimd = (hw & HWCAP_ASIMD) != 0;
    c.asimdhp = (hw & HWCAP_ASIMDHP) != 0;
    c.asimddp = (hw & HWCAP_ASIMDDP) != 0;
#endif
    std::ifstream in("/proc/cpuinfo");
    std::string line;
    while (std::getline(in, line))
      if (line.rfind("model name", 0) == 0 || (c.model.empty() && line.rfind("CPU part", 0) == 0)) {
        const auto p = line.find(':');
        if (p != std::string::npos) c.model = line.substr(p + 2);
        if (line.rfind("model name", 0) == 0) break;  // aarch64 has no model name: "CPU part 0xd42" stands
      }
    c.cores = int(std::max(1u, std::thread::hardware_concurrency()));
    return c;
  }();
  return f;
}

bool isa_supported(rt::CpuIsa isa) {
  const auto& f = cpu_features();
  switch (isa) {
    case rt::CpuIsa::Auto:
    case rt::CpuIsa::Scalar: return true;
    case rt::CpuIsa::Avx2: return f.avx2 && f.fma && f.f16c;
    case rt::CpuIsa::Avx512: return f.avx512f && f.avx512bw && f.avx512vl && f.avx512dq && f.fma && f.f16c;
    case rt::CpuIsa::Neon: return f.asimd;
    case rt::CpuIsa::NeonFp16: return f.asimd && f.asimdhp;
  }
  return false;
}

rt::CpuIsa best_isa() {
  if (isa_supported(rt::CpuIsa::Avx512)) return rt::CpuIsa::Avx512;
  if (isa_supported(rt::CpuIsa::Avx2)) return rt::CpuIsa::Avx2;
  if (isa_supported(rt::CpuIsa::NeonFp16)) return rt::CpuIsa::NeonFp16;
  if (isa_supported(rt::CpuIsa::Neon)) return rt::CpuIsa::Neon;
  return rt::CpuIsa::Scalar;
}

rt::CpuIsa select_isa(rt::CpuIsa r) {
  if (r == rt::CpuIsa::Auto) return best_isa();
  if (!isa_supported(r))
    fail(ErrorCategory::Device, "CPU ISA level '{}' was requested, but this CPU ('{}') does not support it (best: {})",
         rt::to_string(r), cpu_features().model, rt::to_string(best_isa()));
  return r;
}

}  // namespace vilrt::cpu
