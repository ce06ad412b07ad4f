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
// Process-wide configuration (options struct, never the environment): set_backend_options() before
// the first Engine uses the backend (tests turn validation on here). Devices are opened once per
// (index) and shared by every engine of the process.
// Thread-safety: as rt::Backend. Failure: as rt::Backend; a lost device makes execute() throw
// Error(Device) (the context must be rebuilt: create a new one); nothing waits forever.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "vilrt/plan/plan.h"
#include "vilrt/runtime/backend.h"
#include "vilrt/vulkan/device.h"

namespace vilrt::vk {

struct BackendConfig {
  DeviceOptions device;                     // index is overridden by BackendOptions::device_index >= 0
  std::filesystem::path pipeline_cache_dir; // "" = default ($XDG_CACHE_HOME or ~/.cache)/vilrt; "-" = off
  std::vector<plan::KernelKind> cpu_kinds;  // kinds forced onto the CPU (tests, bisecting)
  bool timestamps = true;                   // per-kernel timestamp queries when profiling
  bool trace = false;                       // debugging: one submission per kernel, each timed and printed
  // With trace on a host-visible arena: called after each kernel with the device arena's bytes.
  std::function<void(uint32_t kernel, const uint8_t* arena)> on_kernel;
};

void set_backend_options(const BackendConfig& c);
BackendConfig backend_options();

// The shared device for a backend device index (-1 = best), created on first use.
std::shared_ptr<Device> shared_device(int index);

// Why kernel k of p cannot run on `dev` ("" = it can): the reason `vilrt inspect` lists.
std::string unsupported_reason(const plan::Plan& p, uint32_t k, const Device& dev);

// Precision variant a plan kernel runs in on this device.
shaders::Precision kernel_precision(const plan::Plan& p, uint32_t k, const Capabilities& caps);

// Load-time statistics of the last prepared segment (cold/warm start reporting).
struct PrepareStats {
  double seconds = 0, pipeline_seconds = 0;
  size_t pipelines = 0;
  CacheState cache = CacheState::Disabled;
  std::string cache_file;
};
PrepareStats last_prepare_stats();

}  // namespace vilrt::vk
