#include "vilrt/vulkan/loader.h"

#include <dlfcn.h>

#include "vilrt/error.h"

namespace vilrt::vk {

GlobalTable load_loader(const std::string& library) {
  const std::string name = library.empty() ? "libvulkan.so.1" : library;
  // Never dlclose'd: the driver's exit-time handlers and every table built from it point into it.
  // dlopen of an already-open library returns the same handle (reference-counted).
  void* lib = dlopen(name.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!lib) fail(ErrorCategory::Device, "no Vulkan loader: cannot open '{}' ({})", name, dlerror());
  GlobalTable g;
  g.library = name;
  g.vkGetInstanceProcAddr = reinterpret_cast<PFN_vkGetInstanceProcAddr>(dlsym(lib, "vkGetInstanceProcAddr"));
  if (!g.vkGetInstanceProcAddr) fail(ErrorCategory::Device, "Vulkan loader '{}' has no vkGetInstanceProcAddr", name);
#define VILRT_VK_LOAD_GLOBAL(fn) g.fn = reinterpret_cast<PFN_##fn>(g.vkGetInstanceProcAddr(nullptr, #fn));
  VILRT_VK_GLOBAL_FUNCS(VILRT_VK_LOAD_GLOBAL)
#undef VILRT_VK_LOAD_GLOBAL
  if (!g.vkCreateInstance || !g.vkEnumerateInstanceLayerProperties || !g.vkEnumerateInstanceExtensionProperties)
    fail(ErrorCategory::Device, "Vulkan loader '{}' lacks the global entry points", name);
  return g;
}

InstanceTable InstanceTable::load(const GlobalTable& g, VkInstance instance) {
  if (!g.vkGetInstanceProcAddr || !instance) fail(ErrorCategory::Internal, "InstanceTable::load without a loader or an instance");
  InstanceTable t;
#define VILRT_VK_LOAD_INST(fn) t.fn = reinterpret_cast<PFN_##fn>(g.vkGetInstanceProcAddr(instance, #fn));
  VILRT_VK_INSTANCE_FUNCS(VILRT_VK_LOAD_INST)
#undef VILRT_VK_LOAD_INST
#define VILRT_VK_REQUIRE(fn) \
  if (!t.fn) fail(ErrorCategory::Device, "Vulkan instance function {} is not available", #fn);
  VILRT_VK_REQUIRE(vkDestroyInstance)
  VILRT_VK_REQUIRE(vkEnumeratePhysicalDevices)
  VILRT_VK_REQUIRE(vkGetPhysicalDeviceProperties)
  VILRT_VK_REQUIRE(vkCreateDevice)
  VILRT_VK_REQUIRE(vkGetDeviceProcAddr)
  VILRT_VK_REQUIRE(vkGetPhysicalDeviceProperties2)
  VILRT_VK_REQUIRE(vkGetPhysicalDeviceFeatures2)
#undef VILRT_VK_REQUIRE
  return t;
}

DeviceTable DeviceTable::load(const InstanceTable& it, VkDevice device) {
  if (!it.vkGetDeviceProcAddr || !device) fail(ErrorCategory::Internal, "DeviceTable::load without an instance table or a device");
  DeviceTable t;
#define VILRT_VK_LOAD_DEV(fn)                                                      \
  t.fn = reinterpret_cast<PFN_##fn>(it.vkGetDeviceProcAddr(device, #fn));          \
  if (!t.fn) fail(ErrorCategory::Device, "Vulkan device function {} is not available", #fn);
  VILRT_VK_DEVICE_FUNCS(VILRT_VK_LOAD_DEV)
#undef VILRT_VK_LOAD_DEV
  return t;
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
