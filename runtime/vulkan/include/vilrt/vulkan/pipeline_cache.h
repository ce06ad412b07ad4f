// vilrt/vulkan/pipeline_cache.h — the one VkPipelineCache of a device, persisted to disk.
//
// The file name is keyed by vendor, device, driver version, pipelineCacheUUID and the plan hash:
//   <dir>/vilrt-<vendor>-<device>-<driver>-<uuid>-<planhash>.vkpc
// Its contents are checked (size, Vulkan header version, vendor, device, UUID) before Vulkan sees
// them; any mismatch or damage is a cache miss (logged), never a crash. save() writes a temporary
// file and renames it. The VkPipelineCache handle never changes once created: it is created on the
// first handle() or open(), seeded from the file when open() comes first, and a file opened after
// pipelines were made is merged into it (vkMergePipelineCaches), so a pipeline library holding this
// object never sees a destroyed handle. Ownership: owns the VkPipelineCache. Thread-safety: the
// Vulkan object is internally synchronised; handle()/open()/save() are serialised by a mutex.
// Failure: open() never throws for file problems; Vulkan failures throw Error(Device).
#pragma once

#include <cstdint>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include "vilrt/vulkan/capabilities.h"

namespace vilrt::vk {

enum class CacheState : uint8_t { Disabled, Miss, Hit, Rejected };
const char* to_string(CacheState s);

class PipelineCache {
 public:
  // `vd` must outlive the cache (the owning Device holds both).
  PipelineCache(const DeviceTable& vd, VkDevice dev, const Capabilities& caps);
  ~PipelineCache();
  PipelineCache(const PipelineCache&) = delete;
  PipelineCache& operator=(const PipelineCache&) = delete;

  // Seeds the cache from <dir>/<key file> (first call only; later calls just change the save key).
  // dir empty: in-memory only. Returns what happened; `why` says why a file was rejected.
  CacheState open(const std::filesystem::path& dir, uint64_t plan_hash, std::string* why = nullptr);
  // Writes the cache to the current key file (no-op when disabled). Returns false (and `why`) on I/O errors.
  bool save(std::string* why = nullptr);

  VkPipelineCache handle();  // creates the (empty) cache on first use
  std::filesystem::path file() const;
  // Checks a blob's VkPipelineCacheHeaderVersionOne against this device; "" when acceptable.
  static std::string check_header(const std::vector<uint8_t>& data, const Capabilities& caps);

 private:
  const DeviceTable& fn_;
  VkDevice dev_;
  Capabilities caps_;
  VkPipelineCache cache_ = VK_NULL_HANDLE;
  std::filesystem::path dir_;
  uint64_t plan_hash_ = 0;
  bool seeded_ = false;
  std::mutex mutex_;
};

}  // namespace vilrt::vk
