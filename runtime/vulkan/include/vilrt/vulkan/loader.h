// vilrt/vulkan/loader.h — the Vulkan loader, opened at run time (dlopen), and the function table.
//
// vilrt never links libvulkan: a machine without a Vulkan loader still runs every plan on the CPU
// backend, with one clear message. load_loader() opens the library once per process and resolves
// the global functions; load_instance_functions() resolves instance and device functions through
// vkGetInstanceProcAddr (loader trampolines, valid for every instance/device of the process).
// Thread-safety: load_* are serialised by a mutex; the function pointers are then read-only.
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
  X(vkCreateBufferView) X(vkDestroyBufferView) X(vkCreateFence) X(vkDestroyFence) X(vkResetFences) X(vkWaitForFences) X(vkGetFenceStatus)

#define VILRT_VK_DECLARE(name) extern PFN_##name name;
VILRT_VK_GLOBAL_FUNCS(VILRT_VK_DECLARE)
VILRT_VK_INSTANCE_FUNCS(VILRT_VK_DECLARE)
VILRT_VK_DEVICE_FUNCS(VILRT_VK_DECLARE)
#undef VILRT_VK_DECLARE

// Opens the loader library ("" = the platform default, libvulkan.so.1) and resolves the global
// functions. Idempotent for the same library; throws Error(Device) when it cannot be opened.
void load_loader(const std::string& library = "");
// Resolves instance + device functions (optional ones, e.g. debug utils, may stay null).
void load_instance_functions(VkInstance instance);

// "VK_ERROR_DEVICE_LOST" ...
const char* result_name(VkResult r);
// Throws vilrt::Error(Device, "<call> failed: <VkResult>") unless r == VK_SUCCESS.
void check(VkResult r, const char* call);

}  // namespace vilrt::vk
