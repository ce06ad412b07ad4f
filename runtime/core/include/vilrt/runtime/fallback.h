// vilrt/runtime/fallback.h — which plan kernels a backend would send to the CPU, and why.
//
//   auto r = rt::fallback_report(plan, "vulkan");
//   fmt::print("{}", rt::format_fallback_report(r));
//   //   kernel 12 msfm.0.cma (GlobalQueryAttention): kind forced onto the CPU (VulkanOptions::cpu_kinds)
//   //   vulkan (llvmpipe ...): 1 of 169 kernels on CPU
//
// The Engine builds its per-kernel assignment from the same list (unsupported_kernels), so its
// load-time fallback note and `vilrt inspect` always agree.
// Thread-safety: as Backend::availability / supports (const, thread-safe).
// Failure: never throws for an absent or unusable backend (the report says so); a backend name
// that is not in the table is reported as not built (built = false). Internal errors propagate.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "vilrt/plan/plan.h"
#include "vilrt/runtime/backend.h"

namespace vilrt::rt {

// One plan kernel a backend cannot run (the Engine puts it on the CPU backend).
struct KernelFallback {
  uint32_t index = 0;
  std::string name;
  plan::KernelKind kind{};
  std::string reason;  // Backend::supports()'s why, "unsupported" when it gave none
};

struct FallbackReport {
  std::string backend;             // the name asked for
  bool built = false;              // in this build's backend table (registry.h)
  bool available = false;          // Backend::availability()
  std::string unavailable_reason;  // when !built or !available
  std::string device;              // Availability::device when available
  uint32_t kernels = 0;            // kernels in the plan
  std::vector<KernelFallback> on_cpu;  // in plan order; empty when unavailable
};

// Kernels of `p` that `b`, configured by `opts`, does not support, with the reasons (plan order).
std::vector<KernelFallback> unsupported_kernels(const Backend& b, const plan::Plan& p, const BackendOptions& opts = {});

// The report for one backend of the table ("vulkan", "cpu"): availability, then every kernel it
// would send to the CPU.
FallbackReport fallback_report(const plan::Plan& p, std::string_view backend, const BackendOptions& opts = {});

// Text for `vilrt inspect`: one line per kernel sent to the CPU
// ("  kernel 12 msfm.0.cma (GlobalQueryAttention): <reason>") then a summary line
// ("vulkan (<device>): 3 of 169 kernels on CPU" / "vulkan (<device>): all 169 kernels run on vulkan"),
// or the single line "vulkan: unavailable (<reason>)" / "vulkan: not in this build".
std::string format_fallback_report(const FallbackReport& r);

}  // namespace vilrt::rt
