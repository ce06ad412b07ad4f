// Which kernels a backend sends to the CPU: the list the Engine assigns from and `vilrt inspect` prints.
#include "vilrt/runtime/fallback.h"

#include <fmt/format.h>

#include "vilrt/runtime/registry.h"

namespace vilrt::rt {

std::vector<KernelFallback> unsupported_kernels(const Backend& b, const plan::Plan& p, const BackendOptions& opts) {
  std::vector<KernelFallback> v;
  for (uint32_t k = 0; k < uint32_t(p.kernels.size()); ++k) {
    std::string why;
    if (b.supports(p, k, opts, &why)) continue;
    v.push_back({k, p.kernels[k].name, p.kernels[k].kind, why.empty() ? "unsupported" : why});
  }
  return v;
}

FallbackReport fallback_report(const plan::Plan& p, std::string_view backend, const BackendOptions& opts) {
  FallbackReport r;
  r.backend = std::string(backend);
  r.kernels = uint32_t(p.kernels.size());
  const Backend* b = find_backend(backend);
  if (!b) {
    r.unavailable_reason = "not in this build";
    return r;
  }
  r.built = true;
  const Availability av = b->availability(opts);
  if (!av.available) {
    r.unavailable_reason = av.reason.empty() ? "no reason given" : av.reason;
    return r;
  }
  r.available = true;
  r.device = av.device;
  r.on_cpu = unsupported_kernels(*b, p, opts);
  return r;
}

std::string format_fallback_report(const FallbackReport& r) {
  if (!r.built) return fmt::format("{}: not in this build\n", r.backend);
  if (!r.available) return fmt::format("{}: unavailable ({})\n", r.backend, r.unavailable_reason);
  std::string s;
  for (const auto& k : r.on_cpu)
    s += fmt::format("  kernel {} {} ({}): {}\n", k.index, k.name, plan::kernel_kind_name(k.kind), k.reason);
  const std::string who = r.device.empty() ? r.backend : fmt::format("{} ({})", r.backend, r.device);
  if (r.on_cpu.empty()) s += fmt::format("{}: all {} kernels run on {}\n", who, r.kernels, r.backend);
  else s += fmt::format("{}: {} of {} kernels on CPU\n", who, r.on_cpu.size(), r.kernels);
  return s;
}

}  // namespace vilrt::rt
