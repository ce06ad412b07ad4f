// vilrt/vulkan/loader.h — the Vulkan loader, opened at run time (dlopen), and the dispatch tables.
//
// vilrt never links libvulkan: a machine without a Vulkan loader still runs every plan on the CPU
// backend, with one clear message. There are no global function pointers: load_loader() returns the
// global entry points of one loader library; InstanceTable::load() resolves the instance functions of
// one VkInstance through vkGetInstanceProcAddr, DeviceTable::load() the device functions of one
// VkDevice through vkGetDeviceProcAddr (the layer chain of that device's own instance, like volk's
// VolkDeviceTable). Each Device owns its tables; nothing resolved for one instance is used with another.
// Thread-safety: tables are plain values, immutable after load. The library handle is opened with
// dlopen for every load_loader() call (reference-counted by the C library) and never closed, since
// drivers register exit-time handlers that point into it.
// Failure: vilrt::Error(Device) naming the library or the function that could not be resolved.
#pragma once

#define VK_NO_PROTOTYPES
#include <vulkan/vulkan.h>

#include <string>

namespace vilrt::vk {

#define VILRT_VK_GLOBAL_FUNCS(X) \
  X(vkCreateInstance) X(vkEnumerateInstanceLayerProperties) X(vkEnumerateInstanceExtensionProperties) \
  X(vkEnumerateInstanceVersion)

#define VILRT_VK_INSTANCE_FUNCS(X)                                                                   \
  X(vkDestroyInstance) X(vkEnumeratePhysicalDevices) X(vkGetPhysicalDeviceProperties)                \
  X(vkGetPhysicalDeviceProperties2) X(vkGetPhysicalDeviceFeatures2) X(vkGetPhysicalDeviceQueueFamilyProperties) \
  X(vkGetPhysicalDeviceMemoryProperties) X(vkGetPhysicalDeviceFormatProperties) X(vkEnumerateDeviceExtensionProperties) X(vkCreateDevice)   \
  X(vkGetDeviceProcAddr) X(vkCreateDebugUtilsMessengerEXT) X(vkDestroyDebugUtilsMessengerEXT)

#define VILRT_VK_DEVICE_FUNCS(X)                                                                     \
  X(vkDestroyDevice) X(vkGetDeviceQueue) X(vkDeviceWaitIdle) X(vkQueueSubmit) X(vkQueueWaitIdle)     \
  X(vkCreateBuffer) X(vkDestroyBuffer) X(vkGetBufferMemoryRequirements) X(vkAllocateMemory)          \
  X(vkFreeMemory) X(vkBindBufferMemory) X(vkMapMemory) X(vkUnmapMemory) X(vkFlushMappedMemoryRanges) \
  X(vkInvalidateMappedMemoryRanges) X(vkCreateShaderModule) X(vkDestroyShaderModule)                 \
  X(vkCreatePipelineCache) X(vkDestroyPipelineCache) X(vkGetPipelineCacheData)                       \
  X(vkCreateComputePipelines) X(vkDestroyPipeline) X(vkCreatePipelineLayout) X(vkDestroyPipelineLayout) \
  X(vkCreateDescriptorSetLayout) X(vkDestroyDescriptorSetLayout) X(vkCreateDescriptorPool)           \
  X(vkDestroyDescriptorPool) X(vkAllocateDescriptorSets) X(vkFreeDescriptorSets)                     \
  X(vkUpdateDescriptorSets) X(vkCreateCommandPool) X(vkDestroyCommandPool)                           \
  X(vkAllocateCommandBuffers) X(vkFreeCommandBuffers) X(vkBeginCommandBuffer) X(vkEndCommandBuffer)  \
  X(vkCmdBindPipeline) X(vkCmdBindDescriptorSets) X(vkCmdDispatch) X(vkCmdPipelineBarrier)           \
  X(vkCmdCopyBuffer) X(vkCmdFillBuffer) X(vkCmdPushConstants) X(vkCmdWriteTimestamp)                 \
  X(vkCmdResetQueryPool) X(vkCreateQueryPool) X(vkDestroyQueryPool) X(vkGetQueryPoolResults)         \
  X(vkCreateBufferView) X(vkDestroyBufferView) X(vkMergePipelineCaches) X(vkCreateFence) X(vkDestroyFence) X(vkResetFences) X(vkWaitForFences) X(vkGetFenceStatus)

#define VILRT_VK_MEMBER(name) PFN_##name name = nullptr;

// The loader's global entry points (vkEnumerateInstanceVersion may be null on a 1.0 loader).
struct GlobalTable {
  PFN_vkGetInstanceProcAddr vkGetInstanceProcAddr = nullptr;
  VILRT_VK_GLOBAL_FUNCS(VILRT_VK_MEMBER)
  std::string library;  // the library the entry points come from
};

// The instance-level functions of one VkInstance (debug utils stay null unless that instance
// enabled VK_EXT_debug_utils).
struct InstanceTable {
  VILRT_VK_INSTANCE_FUNCS(VILRT_VK_MEMBER)
  static InstanceTable load(const GlobalTable& g, VkInstance instance);
};

// The device-level functions of one VkDevice, from vkGetDeviceProcAddr.
struct DeviceTable {
  VILRT_VK_DEVICE_FUNCS(VILRT_VK_MEMBER)
  static DeviceTable load(const InstanceTable& it, VkDevice device);
};
#undef VILRT_VK_MEMBER

// Opens the loader library ("" = the platform default, libvulkan.so.1) and resolves its global
// functions. Throws Error(Device) when it cannot be opened or lacks them.
GlobalTable load_loader(const std::string& library = "");

// "VK_ERROR_DEVICE_LOST" ...
const char* result_name(VkResult r);
// Throws vilrt::Error(Device, "<call> failed: <VkResult>") unless r == VK_SUCCESS.
void check(VkResult r, const char* call);

}  // namespace vilrt::vk
