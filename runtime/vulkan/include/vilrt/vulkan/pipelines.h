// vilrt/vulkan/pipelines.h — compute pipelines of a device, keyed by (shader family, precision
// variant, specialization constants). Every pipeline shares one descriptor-set layout (binding 0 =
// the kernel's parameter block, a uniform buffer; bindings 1..kMaxBuffers = storage buffers;
// bindings kFirstTexel..kFirstTexel+kMaxBuffers-1 = uniform texel buffers of the same slots) and one
// pipeline layout, so a plan's kernels differ only by pipeline and descriptor set. Pipelines are
// created through the device's VkPipelineCache (its current handle, see PipelineCache); prepare() creates many at once on worker threads.
//
// Ownership: owns shader modules, layouts and pipelines (destroyed with the library). Thread-safety:
// get()/prepare() are safe from many threads. Failure: Error(Unsupported) for a (family, precision)
// that is not built; Error(Device) for Vulkan failures, naming the family/variant.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "vilrt/shaders/spirv.h"
#include "vilrt/vulkan/loader.h"
#include "vilrt/vulkan/pipeline_cache.h"

namespace vilrt::vk {

inline constexpr uint32_t kMaxBuffers = 8;   // storage-buffer bindings 1..8 (slot + 1)
inline constexpr uint32_t kFirstTexel = 9;   // uniform-texel-buffer bindings 9..16 (slot + 9)

struct PipelineKey {
  std::string family;
  shaders::Precision precision = shaders::Precision::F32;
  std::vector<std::pair<uint32_t, int32_t>> spec;  // (constant_id, value), sorted by id
  auto operator<=>(const PipelineKey&) const = default;
  std::string str() const;  // "conv1x1.f16s{1=2,10=8}"
};

class PipelineLibrary {
 public:
  // `vd` and `cache` must outlive the library (the owning Device holds all three).
  PipelineLibrary(const DeviceTable& vd, VkDevice dev, PipelineCache& cache);
  ~PipelineLibrary();
  PipelineLibrary(const PipelineLibrary&) = delete;
  PipelineLibrary& operator=(const PipelineLibrary&) = delete;

  VkPipeline get(const PipelineKey& key);
  // Creates every missing pipeline of `keys` using up to `threads` threads (0 = hardware threads).
  void prepare(const std::vector<PipelineKey>& keys, unsigned threads = 0);

  VkDescriptorSetLayout set_layout() const { return set_layout_; }
  VkPipelineLayout layout() const { return layout_; }
  size_t size() const;
  double compile_seconds() const;  // total wall time spent creating pipelines

 private:
  VkShaderModule module(const PipelineKey& key);
  VkPipeline create(const PipelineKey& key);

  const DeviceTable& fn_;
  VkDevice dev_;
  PipelineCache& cache_;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, shaders::Precision>, VkShaderModule> modules_;
  std::map<PipelineKey, VkPipeline> pipelines_;
  double compile_seconds_ = 0;
};

}  // namespace vilrt::vk
