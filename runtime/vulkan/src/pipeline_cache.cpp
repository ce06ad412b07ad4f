#include "vilrt/vulkan/pipeline_cache.h"

#include <cstring>
#include <fstream>

#include <unistd.h>

#include <fmt/format.h>

#include "vilrt/error.h"

namespace vilrt::vk {

const char* to_string(CacheState s) {
  switch (s) {
    case CacheState::Disabled: return "disabled";
    case CacheState::Miss: return "miss";
    case CacheState::Hit: return "hit";
    case CacheState::Rejected: return "rejected";
  }
  return "?";
}

namespace {
VkPipelineCache create_cache(const DeviceTable& fn, VkDevice dev, const std::vector<uint8_t>& data) {
  VkPipelineCacheCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  ci.initialDataSize = data.size();
  ci.pInitialData = data.empty() ? nullptr : data.data();
  VkPipelineCache c = VK_NULL_HANDLE;
  check(fn.vkCreatePipelineCache(dev, &ci, nullptr, &c), "vkCreatePipelineCache");
  return c;
}
}  // namespace

PipelineCache::PipelineCache(const DeviceTable& vd, VkDevice dev, const Capabilities& caps) : fn_(vd), dev_(dev), caps_(caps) {}

PipelineCache::~PipelineCache() {
  if (cache_) fn_.vkDestroyPipelineCache(dev_, cache_, nullptr);
}

VkPipelineCache PipelineCache::handle() {
  std::lock_guard lock(mutex_);
  if (!cache_) cache_ = create_cache(fn_, dev_, {});
  return cache_;
}

std::filesystem::path PipelineCache::file() const {
  if (dir_.empty()) return {};
  std::string uuid;
  for (uint8_t b : caps_.pipeline_cache_uuid) uuid += fmt::format("{:02x}", b);
  return dir_ / fmt::format("vilrt-{:04x}-{:04x}-{:08x}-{}-{:016x}.vkpc", caps_.vendor_id, caps_.device_id,
                            caps_.driver_version, uuid, plan_hash_);
}

std::string PipelineCache::check_header(const std::vector<uint8_t>& d, const Capabilities& caps) {
  if (d.size() < 32) return fmt::format("{} bytes, shorter than the 32-byte header", d.size());
  uint32_t w[4];
  std::memcpy(w, d.data(), 16);
  // VkPipelineCacheHeaderVersionOne: headerSize must be 32 (VUID-...-headerSize-04967)
  if (w[0] != 32) return fmt::format("header size {} invalid (expected 32)", w[0]);
  if (w[1] != VK_PIPELINE_CACHE_HEADER_VERSION_ONE) return fmt::format("header version {} (expected 1)", w[1]);
  if (w[2] != caps.vendor_id || w[3] != caps.device_id)
    return fmt::format("made by vendor 0x{:x} device 0x{:x}, this is 0x{:x} 0x{:x}", w[2], w[3], caps.vendor_id, caps.device_id);
  if (std::memcmp(d.data() + 16, caps.pipeline_cache_uuid.data(), VK_UUID_SIZE) != 0) return "pipelineCacheUUID differs";
  return "";
}

CacheState PipelineCache::open(const std::filesystem::path& dir, uint64_t plan_hash, std::string* why) {
  std::lock_guard lock(mutex_);
  dir_ = dir;
  plan_hash_ = plan_hash;
  if (dir.empty()) return CacheState::Disabled;
  if (seeded_) return CacheState::Miss;  // one cache per device: only the first plan seeds it
  seeded_ = true;
  std::error_code ec;
  const auto f = file();
  if (!std::filesystem::exists(f, ec)) return CacheState::Miss;
  std::ifstream in(f, std::ios::binary);
  std::vector<uint8_t> data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string bad = in.bad() ? "read error" : check_header(data, caps_);
  if (!bad.empty()) {
    if (why) *why = fmt::format("{}: {}", f.string(), bad);
    return CacheState::Rejected;
  }
  VkPipelineCache seeded = VK_NULL_HANDLE;
  VkPipelineCacheCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  ci.initialDataSize = data.size();
  ci.pInitialData = data.data();
  if (fn_.vkCreatePipelineCache(dev_, &ci, nullptr, &seeded) != VK_SUCCESS) {  // driver refused: a miss
    if (why) *why = fmt::format("{}: the driver refused the data", f.string());
    return CacheState::Rejected;
  }
  if (!cache_) {  // no pipeline made yet: the seeded cache becomes the device's cache
    cache_ = seeded;
    return CacheState::Hit;
  }
  // Pipelines were already made through cache_ (whose handle others hold): merge into it.
  const VkResult r = fn_.vkMergePipelineCaches(dev_, cache_, 1, &seeded);
  fn_.vkDestroyPipelineCache(dev_, seeded, nullptr);
  if (r != VK_SUCCESS) {
    if (why) *why = fmt::format("{}: vkMergePipelineCaches failed: {}", f.string(), result_name(r));
    return CacheState::Rejected;
  }
  return CacheState::Hit;
}

bool PipelineCache::save(std::string* why) {
  std::lock_guard lock(mutex_);
  if (dir_.empty()) return true;
  if (!cache_) cache_ = create_cache(fn_, dev_, {});
  size_t n = 0;
  check(fn_.vkGetPipelineCacheData(dev_, cache_, &n, nullptr), "vkGetPipelineCacheData");
  std::vector<uint8_t> data(n);
  if (n) check(fn_.vkGetPipelineCacheData(dev_, cache_, &n, data.data()), "vkGetPipelineCacheData");
  data.resize(n);
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  const auto f = file();
  // Atomic: a temp file of this process (pid + object, so two processes or two devices never share
  // one) renamed over the cache file; readers see the old file or the complete new one.
  const auto tmp = f.string() + fmt::format(".tmp{}-{:x}", ::getpid(), uintptr_t(this));
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (out) out.write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size()));
    if (out) out.flush();
    if (!out) {
      if (why) *why = fmt::format("cannot write {} (the cache is not saved; the engine runs without it)", tmp);
      out.close();
      std::filesystem::remove(tmp, ec);
      return false;
    }
  }
  std::filesystem::rename(tmp, f, ec);
  if (ec) {
    if (why) *why = fmt::format("cannot rename {} to {}: {}", tmp, f.string(), ec.message());
    std::filesystem::remove(tmp, ec);
    return false;
  }
  return true;
}

}  // namespace vilrt::vk
