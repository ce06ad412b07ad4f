#include "vilrt/vulkan/loader.h"

#include <dlfcn.h>

#include <mutex>

#include "vilrt/error.h"

namespace vilrt::vk {

#define VILRT_VK_DEFINE(name) PFN_##name name = nullptr;
VILRT_VK_GLOBAL_FUNCS(VILRT_VK_DEFINE)
VILRT_VK_INSTANCE_FUNCS(VILRT_VK_DEFINE)
VILRT_VK_DEVICE_FUNCS(VILRT_VK_DEFINE)
#undef VILRT_VK_DEFINE

namespace {
std::mutex g_mutex;
void* g_lib = nullptr;
std::string g_lib_name;
PFN_vkGetInstanceProcAddr g_gipa = nullptr;
}  // namespace

void load_loader(const std::string& library) {
  std::lock_guard lock(g_mutex);
  const std::string name = library.empty() ? "libvulkan.so.1" : library;
  if (g_lib && name == g_lib_name) return;
  void* lib = dlopen(name.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!lib) fail(ErrorCategory::Device, "no Vulkan loader: cannot open '{}' ({})", name, dlerror());
  auto gipa = reinterpret_cast<PFN_vkGetInstanceProcAddr>(dlsym(lib, "vkGetInstanceProcAddr"));
  if (!gipa) {
    dlclose(lib);
    fail(ErrorCategory::Device, "Vulkan loader '{}' has no vkGetInstanceProcAddr", name);
  }
  g_lib = lib;  // kept open for the process lifetime (function pointers point into it)
  g_lib_name = name;
  g_gipa = gipa;
#define VILRT_VK_LOAD_GLOBAL(fn) fn = reinterpret_cast<PFN_##fn>(g_gipa(nullptr, #fn));
  VILRT_VK_GLOBAL_FUNCS(VILRT_VK_LOAD_GLOBAL)
#undef VILRT_VK_LOAD_GLOBAL
  if (!vkCreateInstance || !vkEnumerateInstanceLayerProperties || !vkEnumerateInstanceExtensionProperties)
    fail(ErrorCategory::Device, "Vulkan loader '{}' lacks the global entry points", name);
}

void load_instance_functions(VkInstance instance) {
  std::lock_guard lock(g_mutex);
  if (!g_gipa) fail(ErrorCategory::Internal, "Vulkan loader not loaded before instance functions");
// Keep an earlier non-null pointer: an instance without an extension (e.g. debug utils) returns null
// for its functions, which must not clear what another instance resolved.
#define VILRT_VK_LOAD_INST(fn) \
  if (auto f = reinterpret_cast<PFN_##fn>(g_gipa(instance, #fn))) fn = f;
  VILRT_VK_INSTANCE_FUNCS(VILRT_VK_LOAD_INST)
  VILRT_VK_DEVICE_FUNCS(VILRT_VK_LOAD_INST)
#undef VILRT_VK_LOAD_INST
#define VILRT_VK_REQUIRE(fn) \
  if (!fn) fail(ErrorCategory::Device, "Vulkan function {} is not available", #fn);
  VILRT_VK_DEVICE_FUNCS(VILRT_VK_REQUIRE)
  VILRT_VK_REQUIRE(vkEnumeratePhysicalDevices)
  VILRT_VK_REQUIRE(vkCreateDevice)
  VILRT_VK_REQUIRE(vkGetPhysicalDeviceProperties2)
  VILRT_VK_REQUIRE(vkGetPhysicalDeviceFeatures2)
#undef VILRT_VK_REQUIRE
}

const char* result_name(VkResult r) {
  switch (r) {
#define C(x) case x: return #x;
    C(VK_SUCCESS) C(VK_NOT_READY) C(VK_TIMEOUT) C(VK_EVENT_SET) C(VK_EVENT_RESET) C(VK_INCOMPLETE)
    C(VK_ERROR_OUT_OF_HOST_MEMORY) C(VK_ERROR_OUT_OF_DEVICE_MEMORY) C(VK_ERROR_INITIALIZATION_FAILED)
    C(VK_ERROR_DEVICE_LOST) C(VK_ERROR_MEMORY_MAP_FAILED) C(VK_ERROR_LAYER_NOT_PRESENT)
    C(VK_ERROR_EXTENSION_NOT_PRESENT) C(VK_ERROR_FEATURE_NOT_PRESENT) C(VK_ERROR_INCOMPATIBLE_DRIVER)
    C(VK_ERROR_TOO_MANY_OBJECTS) C(VK_ERROR_FORMAT_NOT_SUPPORTED) C(VK_ERROR_FRAGMENTED_POOL)
    C(VK_ERROR_UNKNOWN) C(VK_ERROR_OUT_OF_POOL_MEMORY) C(VK_ERROR_INVALID_EXTERNAL_HANDLE)
    C(VK_ERROR_FRAGMENTATION) C(VK_PIPELINE_COMPILE_REQUIRED)
#undef C
    default: return "VkResult(?)";
  }
}

void check(VkResult r, const char* call) {
  if (r != VK_SUCCESS) fail(ErrorCategory::Device, "{} failed: {} ({})", call, result_name(r), int(r));
}

}  // namespace vilrt::vk
