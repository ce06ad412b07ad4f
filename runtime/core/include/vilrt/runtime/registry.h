// vilrt/runtime/registry.h — the explicit backend table ("cpu", "vulkan").
//
// No static-initializer registration: runtime/core/src/registry.cpp lists every backend compiled
// into this build. A backend library provides its factory (declared here) and the table calls it.
// Thread-safety: find_backend() returns process-wide singletons created on first use (thread-safe
// magic statics); Backends are stateless or internally synchronised.
// Failure: find_backend() returns nullptr for an unknown or not-built name; backend_names() lists
// what this build has.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "vilrt/runtime/backend.h"

namespace vilrt::rt {

// Factories, one per backend library (runtime/cpu, runtime/vulkan).
std::unique_ptr<Backend> make_cpu_backend();
std::unique_ptr<Backend> make_vulkan_backend();

const Backend* find_backend(std::string_view name);
// Every backend name this build knows, built or not, with whether it was built in.
struct BackendEntry { std::string name; bool built; };
std::vector<BackendEntry> backend_table();

}  // namespace vilrt::rt
