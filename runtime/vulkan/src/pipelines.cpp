#include "vilrt/vulkan/pipelines.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>

#include <fmt/format.h>

#include "vilrt/error.h"

namespace vilrt::vk {

std::string PipelineKey::str() const {
  std::string s = fmt::format("{}.{}{{", family, shaders::to_string(precision));
  for (size_t i = 0; i < spec.size(); ++i) s += fmt::format("{}{}={}", i ? "," : "", spec[i].first, spec[i].second);
  return s + "}";
}

PipelineLibrary::PipelineLibrary(const DeviceTable& vd, VkDevice dev, PipelineCache& cache) : fn_(vd), dev_(dev), cache_(cache) {
  std::vector<VkDescriptorSetLayoutBinding> b(kFirstTexel + kMaxBuffers);
  for (uint32_t i = 0; i < b.size(); ++i) {
    b[i].binding = i;
    b[i].descriptorType = i == 0 ? VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER
                          : i < kFirstTexel ? VK_DESCRIPTOR_TYPE_STORAGE_BUFFER
                                            : VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
    b[i].descriptorCount = 1;
    b[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
  }
  VkDescriptorSetLayoutCreateInfo li{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  li.bindingCount = uint32_t(b.size());
  li.pBindings = b.data();
  check(fn_.vkCreateDescriptorSetLayout(dev_, &li, nullptr, &set_layout_), "vkCreateDescriptorSetLayout");
  VkPipelineLayoutCreateInfo pi{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  pi.setLayoutCount = 1;
  pi.pSetLayouts = &set_layout_;
  check(fn_.vkCreatePipelineLayout(dev_, &pi, nullptr, &layout_), "vkCreatePipelineLayout");
}

PipelineLibrary::~PipelineLibrary() {
  for (auto& [k, p] : pipelines_) fn_.vkDestroyPipeline(dev_, p, nullptr);
  for (auto& [k, m] : modules_) fn_.vkDestroyShaderModule(dev_, m, nullptr);
  if (layout_) fn_.vkDestroyPipelineLayout(dev_, layout_, nullptr);
  if (set_layout_) fn_.vkDestroyDescriptorSetLayout(dev_, set_layout_, nullptr);
}

VkShaderModule PipelineLibrary::module(const PipelineKey& key) {
  std::lock_guard lock(mutex_);
  auto mk = std::make_pair(key.family, key.precision);
  if (auto it = modules_.find(mk); it != modules_.end()) return it->second;
  const shaders::Spirv* spv = shaders::find(key.family, key.precision);
  if (!spv) fail(ErrorCategory::Unsupported, "no shader '{}' in variant {}", key.family, shaders::to_string(key.precision));
  VkShaderModuleCreateInfo ci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  ci.codeSize = spv->words * 4;
  ci.pCode = spv->code;
  VkShaderModule m = VK_NULL_HANDLE;
  check(fn_.vkCreateShaderModule(dev_, &ci, nullptr, &m), "vkCreateShaderModule");
  modules_[mk] = m;
  return m;
}

VkPipeline PipelineLibrary::create(const PipelineKey& key) {
  const VkShaderModule m = module(key);
  std::vector<VkSpecializationMapEntry> entries(key.spec.size());
  std::vector<int32_t> values(key.spec.size());
  for (size_t i = 0; i < key.spec.size(); ++i) {
    entries[i].constantID = key.spec[i].first;
    entries[i].offset = uint32_t(i * 4);
    entries[i].size = 4;
    values[i] = key.spec[i].second;
  }
  VkSpecializationInfo si{};
  si.mapEntryCount = uint32_t(entries.size());
  si.pMapEntries = entries.data();
  si.dataSize = values.size() * 4;
  si.pData = values.data();
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  ci.stage.module = m;
  ci.stage.pName = "main";
  ci.stage.pSpecializationInfo = &si;
  ci.layout = layout_;
  VkPipeline p = VK_NULL_HANDLE;
  const auto t0 = std::chrono::steady_clock::now();
  const VkResult r = fn_.vkCreateComputePipelines(dev_, cache_.handle(), 1, &ci, nullptr, &p);
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (r != VK_SUCCESS) fail(ErrorCategory::Device, "vkCreateComputePipelines({}) failed: {}", key.str(), result_name(r));
  std::lock_guard lock(mutex_);
  compile_seconds_ += dt;
  auto [it, inserted] = pipelines_.emplace(key, p);
  if (!inserted) {  // another thread won the race
    fn_.vkDestroyPipeline(dev_, p, nullptr);
    return it->second;
  }
  return p;
}

VkPipeline PipelineLibrary::get(const PipelineKey& key) {
  {
    std::lock_guard lock(mutex_);
    if (auto it = pipelines_.find(key); it != pipelines_.end()) return it->second;
  }
  return create(key);
}

void PipelineLibrary::prepare(const std::vector<PipelineKey>& keys, unsigned threads) {
  std::vector<PipelineKey> todo;
  {
    std::lock_guard lock(mutex_);
    for (const auto& k : keys)
      if (!pipelines_.count(k) && std::find(todo.begin(), todo.end(), k) == todo.end()) todo.push_back(k);
  }
  for (const auto& k : todo) module(k);  // modules first (serial, cheap)
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  threads = std::min<unsigned>(threads, unsigned(todo.size()));
  if (threads <= 1) {
    for (const auto& k : todo) create(k);
    return;
  }
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  std::exception_ptr err;
  std::mutex err_mutex;
  for (unsigned t = 0; t < threads; ++t)
    pool.emplace_back([&] {
      for (size_t i; (i = next++) < todo.size();) {
        try {
          create(todo[i]);
        } catch (...) {
          std::lock_guard l(err_mutex);
          if (!err) err = std::current_exception();
        }
      }
    });
  for (auto& th : pool) th.join();
  if (err) std::rethrow_exception(err);
}

size_t PipelineLibrary::size() const {
  std::lock_guard lock(mutex_);
  return pipelines_.size();
}

double PipelineLibrary::compile_seconds() const {
  std::lock_guard lock(mutex_);
  return compile_seconds_;
}

}  // namespace vilrt::vk
