#include "vilrt/vulkan/capabilities.h"

#include <algorithm>

#include <fmt/format.h>

#include "vilrt/plan/plan.h"

namespace vilrt::vk {

const char* device_type_name(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete GPU";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated GPU";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual GPU";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "CPU";
    default: return "other";
  }
}

int device_type_rank(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 0;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 1;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 4;
    default: return 3;
  }
}

Capabilities probe(const InstanceTable& vi, VkPhysicalDevice pd) {
  Capabilities c;
  VkPhysicalDeviceSubgroupProperties sg{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceSubgroupSizeControlProperties sgc{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_PROPERTIES};
  VkPhysicalDeviceDriverProperties drv{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  VkPhysicalDeviceProperties base{};
  vi.vkGetPhysicalDeviceProperties(pd, &base);
  const bool v12 = base.apiVersion >= VK_API_VERSION_1_2;
  const bool v13 = base.apiVersion >= VK_API_VERSION_1_3;
  p2.pNext = &sg;
  sg.pNext = v12 ? static_cast<void*>(&drv) : nullptr;
  drv.pNext = v13 ? static_cast<void*>(&sgc) : nullptr;
  vi.vkGetPhysicalDeviceProperties2(pd, &p2);
  const VkPhysicalDeviceProperties& p = p2.properties;
  c.name = p.deviceName;
  c.vendor_id = p.vendorID;
  c.device_id = p.deviceID;
  c.driver_version = p.driverVersion;
  c.api_version = p.apiVersion;
  c.type = p.deviceType;
  std::copy(std::begin(p.pipelineCacheUUID), std::end(p.pipelineCacheUUID), c.pipeline_cache_uuid.begin());
  if (v12) { c.driver_name = drv.driverName; c.driver_info = drv.driverInfo; }
  c.subgroup_size = sg.subgroupSize;
  c.min_subgroup_size = c.max_subgroup_size = sg.subgroupSize;
  if (v13) { c.min_subgroup_size = sgc.minSubgroupSize; c.max_subgroup_size = sgc.maxSubgroupSize; }
  const bool sg_compute = sg.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT;
  c.subgroup_basic = sg_compute && (sg.supportedOperations & VK_SUBGROUP_FEATURE_BASIC_BIT);
  c.subgroup_arithmetic = sg_compute && (sg.supportedOperations & VK_SUBGROUP_FEATURE_ARITHMETIC_BIT);
  c.subgroup_shuffle = sg_compute && (sg.supportedOperations & VK_SUBGROUP_FEATURE_SHUFFLE_BIT);

  VkPhysicalDevice16BitStorageFeatures s16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
  VkPhysicalDeviceShaderFloat16Int8Features f16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_FLOAT16_INT8_FEATURES};
  VkPhysicalDeviceSubgroupSizeControlFeatures sgcf{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_FEATURES};
  VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  f2.pNext = &s16;
  s16.pNext = &f16;
  f16.pNext = v13 ? static_cast<void*>(&sgcf) : nullptr;
  vi.vkGetPhysicalDeviceFeatures2(pd, &f2);
  c.fp16_storage = s16.storageBuffer16BitAccess;
  c.fp16_arithmetic = f16.shaderFloat16;
  c.int8_arithmetic = f16.shaderInt8;
  c.subgroup_size_control = v13 && sgcf.subgroupSizeControl;

  const VkPhysicalDeviceLimits& l = p.limits;
  c.max_workgroup_invocations = l.maxComputeWorkGroupInvocations;
  for (int i = 0; i < 3; ++i) {
    c.max_workgroup_size[size_t(i)] = l.maxComputeWorkGroupSize[i];
    c.max_workgroup_count[size_t(i)] = l.maxComputeWorkGroupCount[i];
  }
  c.max_shared_memory = l.maxComputeSharedMemorySize;
  c.max_push_constants = l.maxPushConstantsSize;
  c.max_storage_buffer_range = l.maxStorageBufferRange;
  c.max_uniform_buffer_range = l.maxUniformBufferRange;
  c.min_storage_offset_alignment = l.minStorageBufferOffsetAlignment;
  c.min_uniform_offset_alignment = l.minUniformBufferOffsetAlignment;
  c.max_bound_descriptor_sets = l.maxBoundDescriptorSets;
  c.max_storage_buffers_per_stage = l.maxPerStageDescriptorStorageBuffers;
  c.timestamp_period_ns = l.timestampPeriod;
  c.min_texel_offset_alignment = std::max<uint64_t>(l.minTexelBufferOffsetAlignment, 1);
  c.max_texel_elements = l.maxTexelBufferElements;
  auto texel_ok = [&](VkFormat f) {
    VkFormatProperties fp{};
    vi.vkGetPhysicalDeviceFormatProperties(pd, f, &fp);
    return (fp.bufferFeatures & VK_FORMAT_FEATURE_UNIFORM_TEXEL_BUFFER_BIT) != 0;
  };
  c.texel_f32 = texel_ok(VK_FORMAT_R32G32B32A32_SFLOAT);
  c.texel_f16 = texel_ok(VK_FORMAT_R16G16B16A16_SFLOAT);
  c.texel_r32 = texel_ok(VK_FORMAT_R32_SFLOAT);
  c.texel_r16 = texel_ok(VK_FORMAT_R16_SFLOAT);

  uint32_t nq = 0;
  vi.vkGetPhysicalDeviceQueueFamilyProperties(pd, &nq, nullptr);
  std::vector<VkQueueFamilyProperties> qs(nq);
  vi.vkGetPhysicalDeviceQueueFamilyProperties(pd, &nq, qs.data());
  bool found = false;
  for (uint32_t i = 0; i < nq; ++i) {  // prefer a compute queue without graphics (async compute)
    if (!(qs[i].queueFlags & VK_QUEUE_COMPUTE_BIT)) continue;
    const bool dedicated = !(qs[i].queueFlags & VK_QUEUE_GRAPHICS_BIT);
    if (!found || dedicated) {
      c.compute_queue_family = i;
      c.timestamp_valid_bits = qs[i].timestampValidBits;
      found = true;
      if (dedicated) break;
    }
  }
  c.timestamps = found && c.timestamp_valid_bits > 0 && l.timestampComputeAndGraphics;
  if (!found) c.max_workgroup_invocations = 0;  // unusable

  VkPhysicalDeviceMemoryProperties mp{};
  vi.vkGetPhysicalDeviceMemoryProperties(pd, &mp);
  for (uint32_t i = 0; i < mp.memoryTypeCount; ++i) {
    const auto f = mp.memoryTypes[i].propertyFlags;
    if ((f & VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT) && (f & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT)) c.unified_memory = true;
  }
  for (uint32_t i = 0; i < mp.memoryHeapCount; ++i)
    if (mp.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) c.device_local_bytes += mp.memoryHeaps[i].size;
  return c;
}

std::string Capabilities::describe() const {
  std::string uuid;
  for (uint8_t b : pipeline_cache_uuid) uuid += fmt::format("{:02x}", b);
  return fmt::format(
      "device: {} ({}), vendor 0x{:04x} device 0x{:04x}, driver {} {} (0x{:x}), Vulkan {}.{}.{}\n"
      "features: fp16 storage {}, fp16 arithmetic {}, int8 {}, subgroup size {} [{}..{}] (arith {}, shuffle {}, "
      "size control {}), timestamps {} ({} bits, {} ns/tick), unified memory {}, texel buffers f32 {} f16 {}\n"
      "limits: workgroup {} invocations [{}, {}, {}], shared {} B, push constants {} B, storage range {} B, "
      "storage offset align {}, uniform offset align {}, {} storage buffers per stage\n"
      "pipeline cache uuid {}",
      name, device_type_name(type), vendor_id, device_id, driver_name, driver_info, driver_version,
      VK_API_VERSION_MAJOR(api_version), VK_API_VERSION_MINOR(api_version), VK_API_VERSION_PATCH(api_version),
      fp16_storage, fp16_arithmetic, int8_arithmetic, subgroup_size, min_subgroup_size, max_subgroup_size,
      subgroup_arithmetic, subgroup_shuffle, subgroup_size_control, timestamps, timestamp_valid_bits,
      timestamp_period_ns, unified_memory, texel_f32, texel_f16, max_workgroup_invocations, max_workgroup_size[0], max_workgroup_size[1],
      max_workgroup_size[2], max_shared_memory, max_push_constants, max_storage_buffer_range,
      min_storage_offset_alignment, min_uniform_offset_alignment, max_storage_buffers_per_stage, uuid);
}

std::vector<std::string> Capabilities::missing(const plan::DeviceFeatures& r) const {
  std::vector<std::string> m;
  if (r.fp16_storage && !fp16_storage) m.push_back("fp16 storage (storageBuffer16BitAccess)");
  if (r.fp16_arithmetic && !fp16_arithmetic) m.push_back("fp16 arithmetic (shaderFloat16)");
  if (r.subgroup_size && (r.subgroup_size < min_subgroup_size || r.subgroup_size > max_subgroup_size))
    m.push_back(fmt::format("subgroup size {} (device: {}..{})", r.subgroup_size, min_subgroup_size, max_subgroup_size));
  return m;
}

}  // namespace vilrt::vk
