// vilrt/vulkan/capabilities.h — what one physical device can do, probed once, in one record.
//
// Everything the backend decides on (variant per kernel, workgroup sizes, fallback to the CPU) reads
// this record; nothing about a device is assumed (lavapipe and GPUs differ; 16-bit storage and
// float16 arithmetic are probed independently). The plan's required features are checked against it.
// Value type; thread-safe to read. probe() throws nothing beyond Vulkan call failures (Error(Device)).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "vilrt/vulkan/loader.h"

namespace vilrt::plan { struct DeviceFeatures; }

namespace vilrt::vk {

struct Capabilities {
  // identity
  std::string name;
  std::string driver_name, driver_info;
  uint32_t vendor_id = 0, device_id = 0, driver_version = 0, api_version = 0;
  VkPhysicalDeviceType type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
  std::array<uint8_t, VK_UUID_SIZE> pipeline_cache_uuid{};
  // features
  bool fp16_storage = false;      // storageBuffer16BitAccess
  bool fp16_arithmetic = false;   // shaderFloat16
  bool int8_arithmetic = false;   // shaderInt8
  bool subgroup_size_control = false;
  uint32_t subgroup_size = 0, min_subgroup_size = 0, max_subgroup_size = 0;
  bool subgroup_basic = false, subgroup_arithmetic = false, subgroup_shuffle = false;
  bool timestamps = false;        // compute queue has timestampValidBits > 0
  uint32_t timestamp_valid_bits = 0;
  float timestamp_period_ns = 1.f;
  bool unified_memory = false;    // a DEVICE_LOCAL | HOST_VISIBLE memory type exists
  // Uniform texel buffers of RGBA32F / RGBA16F (one texel = the 4 channels of an NC4HW4 pixel): the
  // conv families read activations and weights through them (one vector fetch per texel; on CPU
  // implementations a storage-buffer load is a per-invocation loop). DeviceOptions can turn them off.
  bool texel_f32 = false, texel_f16 = false;  // RGBA32F / RGBA16F
  bool texel_r32 = false, texel_r16 = false;  // R32F / R16F (single-channel reads of any layout)
  uint64_t min_texel_offset_alignment = 1;
  uint64_t max_texel_elements = 0;
  uint64_t device_local_bytes = 0;
  // limits
  uint32_t max_workgroup_invocations = 0;
  std::array<uint32_t, 3> max_workgroup_size{}, max_workgroup_count{};
  uint32_t max_shared_memory = 0, max_push_constants = 0;
  uint64_t max_storage_buffer_range = 0, max_uniform_buffer_range = 0;
  uint64_t min_storage_offset_alignment = 1, min_uniform_offset_alignment = 1;
  uint32_t max_bound_descriptor_sets = 0, max_storage_buffers_per_stage = 0;
  uint32_t compute_queue_family = 0;

  bool is_cpu() const { return type == VK_PHYSICAL_DEVICE_TYPE_CPU; }
  // Multi-line human description (vilrt inspect / logs).
  std::string describe() const;
  // Plan features this device lacks, one line each ("fp16 storage (storageBuffer16BitAccess)").
  std::vector<std::string> missing(const plan::DeviceFeatures& required) const;
};

const char* device_type_name(VkPhysicalDeviceType t);
// Selection rank: discrete 0, integrated 1, virtual 2, other 3, CPU 4 (lower is preferred).
int device_type_rank(VkPhysicalDeviceType t);

// Probes `pd` through the functions of the instance it was enumerated from.
Capabilities probe(const InstanceTable& vi, VkPhysicalDevice pd);

}  // namespace vilrt::vk
