// The explicit backend table. A backend is listed here, once; nothing registers itself.
#include "vilrt/runtime/registry.h"

namespace vilrt::rt {
namespace {

using Factory = std::unique_ptr<Backend> (*)();

struct Row {
  const char* name;
  Factory make;  // nullptr: not built into this binary
};

constexpr Row kBackends[] = {
    {"cpu", make_cpu_backend},
#if defined(VILRT_HAVE_VULKAN)
    {"vulkan", make_vulkan_backend},
#else
    {"vulkan", nullptr},
#endif
};

}  // namespace

const Backend* find_backend(std::string_view name) {
  static const std::vector<std::unique_ptr<Backend>> instances = [] {
    std::vector<std::unique_ptr<Backend>> v;
    for (const auto& r : kBackends) v.push_back(r.make ? r.make() : nullptr);
    return v;
  }();
  for (size_t i = 0; i < std::size(kBackends); ++i)
    if (name == kBackends[i].name) return instances[i].get();
  return nullptr;
}

std::vector<BackendEntry> backend_table() {
  std::vector<BackendEntry> v;
  for (const auto& r : kBackends) v.push_back({r.name, r.make != nullptr});
  return v;
}

}  // namespace vilrt::rt
