#include "vilrt/vulkan/allocator.h"

#include <algorithm>

#include "vilrt/error.h"

namespace vilrt::vk {

namespace {
const char* usage_name(MemoryUsage u) {
  return u == MemoryUsage::Device ? "device" : u == MemoryUsage::Upload ? "upload" : "readback";
}
VkDeviceSize align_up(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }
}  // namespace

Allocator::Allocator(const InstanceTable& vi, const DeviceTable& vd, VkPhysicalDevice pd, VkDevice dev, const Capabilities& caps,
                     VkDeviceSize block_bytes, int64_t fail_allocation_at)
    : fn_(vd), pd_(pd), dev_(dev), block_bytes_(block_bytes),
      align_(std::max<VkDeviceSize>({16, caps.min_storage_offset_alignment, caps.min_uniform_offset_alignment})),
      fail_at_(fail_allocation_at) {
  vi.vkGetPhysicalDeviceMemoryProperties(pd_, &mem_);
  device_host_visible_ = caps.unified_memory;
}

Allocator::~Allocator() {
  for (Block& b : blocks_) {
    if (b.buffer) fn_.vkDestroyBuffer(dev_, b.buffer, nullptr);
    if (b.memory) fn_.vkFreeMemory(dev_, b.memory, nullptr);
  }
}

uint32_t Allocator::memory_type(uint32_t bits, MemoryUsage usage, bool& host_visible, bool& coherent) const {
  using F = VkMemoryPropertyFlags;
  std::vector<F> prefs;
  const F dl = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, hv = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT,
          hc = VK_MEMORY_PROPERTY_HOST_COHERENT_BIT, ca = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
  switch (usage) {
    case MemoryUsage::Device: prefs = {dl | hv | hc, dl | hv, dl, 0}; break;
    case MemoryUsage::Upload: prefs = {hv | hc, hv}; break;
    case MemoryUsage::Readback: prefs = {hv | hc | ca, hv | ca, hv | hc, hv}; break;
  }
  for (F want : prefs)
    for (uint32_t i = 0; i < mem_.memoryTypeCount; ++i)
      if ((bits & (1u << i)) && (mem_.memoryTypes[i].propertyFlags & want) == want) {
        host_visible = mem_.memoryTypes[i].propertyFlags & hv;
        coherent = mem_.memoryTypes[i].propertyFlags & hc;
        return i;
      }
  fail(ErrorCategory::Device, "no memory type for {} buffers (type bits 0x{:x})", usage_name(usage), bits);
}

int32_t Allocator::new_block(VkDeviceSize bytes, MemoryUsage usage) {
  Block b;
  b.size = std::max(bytes, block_bytes_);
  b.usage = usage;
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = b.size;
  bi.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
             VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT;
  bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  check(fn_.vkCreateBuffer(dev_, &bi, nullptr, &b.buffer), "vkCreateBuffer");
  // From here on a failure (no memory type, a failed allocation, bind or map) releases what this
  // call created before the error propagates, so a refused block leaks nothing.
  try {
    VkMemoryRequirements req{};
    fn_.vkGetBufferMemoryRequirements(dev_, b.buffer, &req);
    bool host = false;
    VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    ai.allocationSize = req.size;
    ai.memoryTypeIndex = memory_type(req.memoryTypeBits, usage, host, b.coherent);
    const int64_t n = allocations_++;
    const bool injected = n == fail_at_;
    VkResult r = injected ? VK_ERROR_OUT_OF_DEVICE_MEMORY : fn_.vkAllocateMemory(dev_, &ai, nullptr, &b.memory);
    if (r != VK_SUCCESS) {
      b.memory = VK_NULL_HANDLE;
      const uint32_t heap = mem_.memoryTypes[ai.memoryTypeIndex].heapIndex;
      fail(ErrorCategory::Device, "vkAllocateMemory of {} bytes ({} memory: memory type {}, heap {} of {} bytes; allocation {}) failed: {}{}",
           req.size, usage_name(usage), ai.memoryTypeIndex, heap, mem_.memoryHeaps[heap].size, n, result_name(r),
           injected ? " (injected by DeviceOptions::fail_allocation_after)" : "");
    }
    check(fn_.vkBindBufferMemory(dev_, b.buffer, b.memory, 0), "vkBindBufferMemory");
    if (host) {
      void* p = nullptr;
      check(fn_.vkMapMemory(dev_, b.memory, 0, VK_WHOLE_SIZE, 0, &p), "vkMapMemory");
      b.mapped = static_cast<uint8_t*>(p);
    }
  } catch (...) {
    if (b.memory != VK_NULL_HANDLE) fn_.vkFreeMemory(dev_, b.memory, nullptr);
    fn_.vkDestroyBuffer(dev_, b.buffer, nullptr);
    throw;
  }
  b.free[0] = b.size;
  blocks_.push_back(std::move(b));
  return int32_t(blocks_.size() - 1);
}

Allocation Allocator::allocate(VkDeviceSize bytes, MemoryUsage usage, VkDeviceSize alignment) {
  std::lock_guard lock(mutex_);
  const VkDeviceSize al = std::max(alignment, align_);
  const VkDeviceSize want = align_up(std::max<VkDeviceSize>(bytes, 1), al);
  auto try_block = [&](int32_t bi) -> Allocation {
    Block& b = blocks_[size_t(bi)];
    for (auto it = b.free.begin(); it != b.free.end(); ++it) {
      const VkDeviceSize start = align_up(it->first, al), end = it->first + it->second;
      if (start + want > end) continue;
      const VkDeviceSize fo = it->first;
      b.free.erase(it);
      if (start > fo) b.free[fo] = start - fo;
      if (start + want < end) b.free[start + want] = end - (start + want);
      Allocation a;
      a.buffer = b.buffer;
      a.offset = start;
      a.size = want;
      a.mapped = b.mapped ? b.mapped + start : nullptr;
      a.coherent = b.coherent;
      a.block = bi;
      return a;
    }
    return {};
  };
  for (size_t i = 0; i < blocks_.size(); ++i)
    if (blocks_[i].usage == usage && blocks_[i].buffer)
      if (Allocation a = try_block(int32_t(i))) return a;
  return try_block(new_block(want, usage));
}

void Allocator::release(Allocation& a) {
  if (!a) return;
  std::lock_guard lock(mutex_);
  Block& b = blocks_.at(size_t(a.block));
  auto [it, inserted] = b.free.emplace(a.offset, a.size);
  if (!inserted) fail(ErrorCategory::Internal, "allocator: double release at offset {}", a.offset);
  auto next = std::next(it);
  if (next != b.free.end() && it->first + it->second == next->first) {
    it->second += next->second;
    b.free.erase(next);
  }
  if (it != b.free.begin()) {
    auto prev = std::prev(it);
    if (prev->first + prev->second == it->first) {
      prev->second += it->second;
      b.free.erase(it);
    }
  }
  a = {};
}

void Allocator::flush(const Allocation& a) const {
  if (!a.mapped || a.coherent) return;
  VkMappedMemoryRange r{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE};
  r.memory = blocks_.at(size_t(a.block)).memory;
  r.offset = 0;
  r.size = VK_WHOLE_SIZE;
  check(fn_.vkFlushMappedMemoryRanges(dev_, 1, &r), "vkFlushMappedMemoryRanges");
}

void Allocator::invalidate(const Allocation& a) const {
  if (!a.mapped || a.coherent) return;
  VkMappedMemoryRange r{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE};
  r.memory = blocks_.at(size_t(a.block)).memory;
  r.offset = 0;
  r.size = VK_WHOLE_SIZE;
  check(fn_.vkInvalidateMappedMemoryRanges(dev_, 1, &r), "vkInvalidateMappedMemoryRanges");
}

VkDeviceSize Allocator::bytes_reserved() const {
  std::lock_guard lock(mutex_);
  VkDeviceSize s = 0;
  for (const Block& b : blocks_) s += b.size;
  return s;
}

VkDeviceSize Allocator::buffer_size(VkBuffer b) const {
  std::lock_guard lock(mutex_);
  for (const Block& bl : blocks_)
    if (bl.buffer == b) return bl.size;
  return 0;
}

}  // namespace vilrt::vk
