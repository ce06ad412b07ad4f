// vilrt/vulkan/device.h — one Vulkan device: instance, physical-device selection, logical device,
// compute queue, and the per-device singletons (allocator, descriptor pool, pipeline cache, pipeline
// library). Validation layers are enabled on request and every message is counted.
//
// Selection: DeviceOptions::index (`--device N`, enumeration order) or `name` (case-insensitive
// substring); otherwise the best type wins — discrete GPU, integrated, virtual, other, then a CPU
// implementation (lavapipe) — ties by enumeration order.
// Ownership: Device owns all its Vulkan objects and its dispatch tables (loader.h: every Vulkan call
// on it goes through its own instance's and device's function pointers, never another instance's);
// share it by std::shared_ptr (contexts and loaded plans keep it alive). Thread-safety: queue submission, descriptor allocation and the validation
// counters are serialised internally; the rest is immutable after creation.
// Failure: Error(Device) with a clear message when there is no loader, no instance, no device (or
// none matching the filter), or a Vulkan call fails (naming the call and VkResult). A lost device
// sets lost() and every later submit fails with Error(Device) instead of hanging.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "vilrt/vulkan/allocator.h"
#include "vilrt/vulkan/capabilities.h"
#include "vilrt/vulkan/pipeline_cache.h"
#include "vilrt/vulkan/pipelines.h"

namespace vilrt::vk {

struct DeviceOptions {
  int index = -1;                    // >= 0: that physical device (enumeration order)
  std::string name;                  // non-empty: first device whose name contains it
  bool validation = false;           // enable VK_LAYER_KHRONOS_validation (if installed)
  bool require_validation = false;   // ... and fail if it is not installed
  bool allow_cpu_device = true;      // accept a CPU implementation (lavapipe / SwiftShader)
  std::string loader_library;        // "" = libvulkan.so.1
  uint32_t descriptor_sets = 4096;   // capacity of the device's descriptor pool
  uint64_t submit_timeout_ns = 120'000'000'000ull;  // a submission that takes longer is an error
  bool texel_buffers = true;         // false: the conv families use their storage-buffer shaders only
  // CPU implementations (lavapipe) allocate and free large host blocks around every dispatch; with
  // glibc's default dynamic thresholds those may be mmap'd and zero-filled each time (measured: 10x
  // slower inference, depending on the process's earlier allocations). true: on a CPU device, fix
  // glibc's mmap threshold at 32 MiB and trim threshold at 64 MiB for the process (mallopt), once.
  bool tune_host_allocator = true;
  // Fault injection, for tests only. fail_allocation_after = N >= 0: the device's allocation number N
  // (0-based count of vkAllocateMemory calls) reports VK_ERROR_OUT_OF_DEVICE_MEMORY without calling
  // the driver, once; later allocations are real. fail_submit_after = N >= 0: submission number N
  // reports VK_ERROR_DEVICE_LOST without reaching the queue, and the device is then lost (every later
  // submit fails at once; rebuild the engine, which gets a new device). -1 = off.
  int64_t fail_allocation_after = -1;
  int64_t fail_submit_after = -1;
};

struct PhysicalDeviceInfo {
  int index;
  std::string name;
  VkPhysicalDeviceType type;
};

// Lists the physical devices (opens the loader and a temporary instance of its own, destroyed before
// returning; devices alive meanwhile are unaffected). Throws like Device::create.
std::vector<PhysicalDeviceInfo> list_devices(const DeviceOptions& opts = {});

struct ValidationStats {
  uint32_t errors = 0, warnings = 0;
  std::vector<std::string> messages;  // the first 64 error/warning messages
};

class Device {
 public:
  static std::shared_ptr<Device> create(const DeviceOptions& opts = {});
  ~Device();
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  const Capabilities& caps() const { return caps_; }
  const DeviceOptions& options() const { return opts_; }
  const DeviceTable& fn() const { return fn_; }             // this device's functions
  const InstanceTable& instance_fn() const { return ifn_; } // its instance's functions
  VkInstance instance() const { return instance_; }
  int index() const { return index_; }
  VkDevice handle() const { return dev_; }
  VkPhysicalDevice physical() const { return pd_; }
  VkQueue queue() const { return queue_; }
  Allocator& allocator() { return *allocator_; }
  PipelineCache& pipeline_cache() { return *cache_; }
  PipelineLibrary& pipelines() { return *pipelines_; }
  bool validation_enabled() const { return messenger_ != VK_NULL_HANDLE; }
  bool host_allocator_tuned() const { return host_allocator_tuned_; }  // DeviceOptions::tune_host_allocator applied
  ValidationStats validation() const;

  // Descriptor sets of the shared layout, from the device's pool (grown by another pool if full).
  std::vector<VkDescriptorSet> allocate_sets(uint32_t count);
  void free_sets(const std::vector<VkDescriptorSet>& sets);

  // Submits one command buffer and waits for it (bounded by submit_timeout_ns). Throws Error(Device)
  // on failure, timeout or a lost device; afterwards lost() is true and the device must be rebuilt.
  // `queued` (optional) is set to true once `fence` has been handed to vkQueueSubmit.
  void submit_and_wait(VkCommandBuffer cmd, VkFence fence, bool* queued = nullptr);
  bool lost() const { return lost_.load(); }
  void mark_lost() { lost_ = true; }

  // The debug-utils callback (public for the C trampoline).
  void on_validation_message(int severity, const char* msg);

 private:
  Device() = default;
  DeviceOptions opts_;
  GlobalTable gfn_;
  InstanceTable ifn_;
  DeviceTable fn_;
  Capabilities caps_;
  int index_ = -1;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice pd_ = VK_NULL_HANDLE;
  VkDevice dev_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  std::unique_ptr<Allocator> allocator_;
  std::unique_ptr<PipelineCache> cache_;
  std::unique_ptr<PipelineLibrary> pipelines_;
  std::vector<VkDescriptorPool> pools_;
  std::unordered_map<VkDescriptorSet, VkDescriptorPool> set_pool_;  // the pool each live set came from
  std::mutex pool_mutex_, queue_mutex_;
  mutable std::mutex val_mutex_;
  ValidationStats val_;
  std::atomic<bool> lost_{false};
  int64_t submits_ = 0;  // submissions so far (under queue_mutex_), for fail_submit_after
  bool host_allocator_tuned_ = false;
};

}  // namespace vilrt::vk
