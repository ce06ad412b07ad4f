// vilrt/vulkan/backend.h — the Vulkan implementation of rt::Backend (runtime/core backend.h).
//
// supports(): a kernel runs on the device when the dispatch table (kernels.h) has its kind, the
// device has the features its precision needs (16-bit storage for FP16 bindings) and its dispatches
// fit the device limits (workgroup counts, storage-buffer range); otherwise the Engine runs it on the
// CPU backend with the transfers inserted, and the reason is kept for `vilrt inspect`.
// prepare(): uploads the segment's weights once (converted to each kernel variant's storage type),
// creates every pipeline through the device's persistent VkPipelineCache (saved afterwards), and
// checks every kernel encodes. create_context(): a device arena, scratch, staging (or direct
// mapping on unified memory) and ONE command buffer holding the whole segment — uploads, every
// dispatch with the barriers its hazards need, downloads — resubmitted by each execute().
//
// Configuration is per engine: EngineOptions::vulkan (rt::VulkanOptions, runtime/core backend.h)
// reaches every call as BackendOptions::vulkan; there is no process-wide setting. Devices are
// opened on first use and shared by every engine whose device options are equal (device_key);
// preparation figures are the engine's (Engine::prepare_stats()).
// Thread-safety: as rt::Backend. Failure: as rt::Backend; a lost device makes execute() throw
// Error(Device) (the context must be rebuilt: create a new one); nothing waits forever.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "vilrt/plan/plan.h"
#include "vilrt/runtime/backend.h"
#include "vilrt/vulkan/device.h"

namespace vilrt::vk {

// The device part of the engine's Vulkan options.
DeviceOptions device_options(const rt::VulkanOptions& o);
// Equal for options that open the same device the same way (the shared-device key).
std::string device_key(const DeviceOptions& o);

// The shared device for these options, created on first use (a lost device is replaced).
std::shared_ptr<Device> shared_device(const rt::VulkanOptions& o = {});

// Why kernel k of p cannot run on `dev` under `o` ("" = it can): the reason `vilrt inspect` lists.
std::string unsupported_reason(const plan::Plan& p, uint32_t k, const Device& dev, const rt::VulkanOptions& o = {});

// Precision variant a plan kernel runs in on this device.
shaders::Precision kernel_precision(const plan::Plan& p, uint32_t k, const Capabilities& caps);

// What the device runs for one plan kernel: the kernel's variant and, in order, the shader family and
// variant of every dispatch prepare() encodes for it (input conversions included; texel families:
// conv4, dw4, pool4, scale4). Tests and tools assert what ran.
struct KernelImpl {
  uint32_t kernel = 0;
  shaders::Precision precision = shaders::Precision::F32;
  std::vector<std::pair<std::string, shaders::Precision>> dispatches;
};
// The implementation of kernels [first, last) of p on `dev`, encoded as prepare() encodes them.
// Throws Error(Unsupported) naming a kernel the device cannot run (unsupported_reason is not empty).
std::vector<KernelImpl> kernel_impls(const plan::Plan& p, uint32_t first, uint32_t last, const Device& dev);

}  // namespace vilrt::vk
