// vilrt/vulkan/allocator.h — the one device-memory allocator of a device: large VkBuffer blocks,
// sub-allocated (first fit, coalescing free list) for the activation arena, the weights, parameter
// blocks and staging buffers.
//
// Ownership: the Allocator owns every block; an Allocation is a handle (buffer + range) that its user
// must give back with release() before the allocator dies (Device destroys it last).
// Thread-safety: allocate/release are serialised by a mutex. Failure: Error(Device) naming the
// request (bytes, usage, memory type and heap with its size) and the VkResult; the allocator stays
// usable (a failed block is not kept). `fail_allocation_at` >= 0 (tests only,
// DeviceOptions::fail_allocation_after) makes that vkAllocateMemory call (0-based) fail once.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <vector>

#include "vilrt/vulkan/capabilities.h"

namespace vilrt::vk {

enum class MemoryUsage : uint8_t {
  Device,    // kernels read/write it; host-visible too where the device offers unified memory
  Upload,    // host writes, device reads (staging); host-visible, coherent
  Readback,  // device writes, host reads; host-visible, cached where possible
};

struct Allocation {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceSize offset = 0, size = 0;
  uint8_t* mapped = nullptr;  // host pointer to byte `offset`, or null when not host-visible
  bool coherent = true;
  int32_t block = -1;
  explicit operator bool() const { return buffer != VK_NULL_HANDLE; }
};

class Allocator {
 public:
  // `vd` (the device's dispatch table) must outlive the allocator (the owning Device holds both).
  Allocator(const InstanceTable& vi, const DeviceTable& vd, VkPhysicalDevice pd, VkDevice dev, const Capabilities& caps,
            VkDeviceSize block_bytes = 64ull << 20, int64_t fail_allocation_at = -1);
  ~Allocator();
  Allocator(const Allocator&) = delete;
  Allocator& operator=(const Allocator&) = delete;

  // `alignment` 0 = the device's storage-buffer offset alignment (at least 16).
  Allocation allocate(VkDeviceSize bytes, MemoryUsage usage, VkDeviceSize alignment = 0);
  void release(Allocation& a);  // no-op on an empty allocation; resets it
  // Host caches: flush after host writes / invalidate before host reads (no-ops when coherent).
  void flush(const Allocation& a) const;
  void invalidate(const Allocation& a) const;

  VkDeviceSize bytes_reserved() const;  // sum of block sizes
  VkDeviceSize buffer_size(VkBuffer b) const;  // size of the block buffer b (0 if not one of ours)
  bool device_is_host_visible() const { return device_host_visible_; }

 private:
  struct Block {
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceSize size = 0;
    uint8_t* mapped = nullptr;
    bool coherent = true;
    MemoryUsage usage = MemoryUsage::Device;
    std::map<VkDeviceSize, VkDeviceSize> free;  // offset -> size
  };
  int32_t new_block(VkDeviceSize bytes, MemoryUsage usage);
  uint32_t memory_type(uint32_t type_bits, MemoryUsage usage, bool& host_visible, bool& coherent) const;

  const DeviceTable& fn_;
  VkPhysicalDevice pd_;
  VkDevice dev_;
  VkDeviceSize block_bytes_, align_;
  int64_t fail_at_ = -1, allocations_ = 0;  // fault injection; vkAllocateMemory calls so far
  VkPhysicalDeviceMemoryProperties mem_{};
  bool device_host_visible_ = false;
  mutable std::mutex mutex_;
  std::vector<Block> blocks_;
};

}  // namespace vilrt::vk
