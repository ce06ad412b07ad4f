#include "vilrt/vulkan/program.h"

#include <algorithm>
#include <cstring>

#include "vilrt/error.h"

namespace vilrt::vk {

namespace {

struct Range {
  VkBuffer b;
  VkDeviceSize lo, hi;
};
bool overlaps(const std::vector<Range>& set, const Range& r) {
  for (const Range& s : set)
    if (s.b == r.b && s.lo < r.hi && r.lo < s.hi) return true;
  return false;
}

}  // namespace

Program::Program(std::shared_ptr<Device> dev, std::vector<Step> steps, bool timestamps)
    : dev_(std::move(dev)), steps_(std::move(steps)), timestamps_(timestamps && dev_->caps().timestamps) {
  VkDevice d = dev_->handle();
  // pipelines first: created in parallel through the device's pipeline cache
  std::vector<PipelineKey> keys;
  for (const Step& s : steps_)
    if (auto* disp = std::get_if<Dispatch>(&s)) keys.push_back(disp->key);
  dev_->pipelines().prepare(keys);

  VkCommandPoolCreateInfo pci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pci.queueFamilyIndex = dev_->caps().compute_queue_family;
  check(dev_->fn().vkCreateCommandPool(d, &pci, nullptr, &pool_), "vkCreateCommandPool");
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = pool_;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  check(dev_->fn().vkAllocateCommandBuffers(d, &ai, &cmd_), "vkAllocateCommandBuffers");
  VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  check(dev_->fn().vkCreateFence(d, &fi, nullptr, &fence_), "vkCreateFence");
  if (timestamps_) {
    VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qi.queryCount = uint32_t(steps_.size() + 1);
    check(dev_->fn().vkCreateQueryPool(d, &qi, nullptr, &queries_), "vkCreateQueryPool");
  }
  record();
}

Program::~Program() {
  VkDevice d = dev_->handle();
  if (submitted_ && fence_) {
    // A submission that has not finished (one that timed out: the device is then marked lost but may
    // still execute it) may still read every object below: leak them rather than free them under it.
    const VkResult r = dev_->fn().vkWaitForFences(d, 1, &fence_, VK_TRUE, dev_->lost() ? 0 : 1'000'000'000ull);
    if (r == VK_TIMEOUT) return;
  }
  dev_->free_sets(sets_);
  for (auto& [t, v] : views_) dev_->fn().vkDestroyBufferView(d, v, nullptr);
  if (queries_) dev_->fn().vkDestroyQueryPool(d, queries_, nullptr);
  if (fence_) dev_->fn().vkDestroyFence(d, fence_, nullptr);
  if (pool_) dev_->fn().vkDestroyCommandPool(d, pool_, nullptr);
  dev_->allocator().release(params_);
  dev_->allocator().release(dummy_);
}

void Program::record() {
  VkDevice d = dev_->handle();
  const auto& caps = dev_->caps();
  size_t nd = 0;
  for (const Step& s : steps_) nd += std::holds_alternative<Dispatch>(s);
  const VkDeviceSize ub_align = std::max<VkDeviceSize>(caps.min_uniform_offset_alignment, 16);
  const VkDeviceSize ub_stride = (sizeof(ParamBlock) + ub_align - 1) / ub_align * ub_align;
  if (nd) {
    params_ = dev_->allocator().allocate(ub_stride * nd, dev_->allocator().device_is_host_visible() ? MemoryUsage::Device
                                                                                                     : MemoryUsage::Upload, ub_align);
    if (!params_.mapped) fail(ErrorCategory::Device, "parameter buffer is not host-visible");
    dummy_ = dev_->allocator().allocate(256, MemoryUsage::Device, std::max<VkDeviceSize>(caps.min_texel_offset_alignment, 256));
    sets_ = dev_->allocate_sets(uint32_t(nd));
  }
  // descriptor sets + parameter blocks
  std::vector<VkWriteDescriptorSet> writes;
  std::vector<VkDescriptorBufferInfo> infos((kMaxBuffers + 1) * nd);
  std::vector<VkBufferView> tviews(kMaxBuffers * nd, VK_NULL_HANDLE);
  // Texel views: the whole buffer in t's format (one view per buffer and format; every view a
  // pipeline sees then has the same size, which CPU implementations specialise on), or, where the
  // buffer holds more texels than maxTexelBufferElements, a window around the bytes t reads. Returns
  // the view and the texel index of its first texel (subtracted from the dispatch's offsets).
  struct View { VkBufferView view; VkDeviceSize first; };
  auto texel_view = [&](const TexelRange& t) -> View {
    const VkDeviceSize texel = texel_bytes(t);
    const VkDeviceSize bytes = dev_->allocator().buffer_size(t.buffer);
    VkDeviceSize base = 0, range = VK_WHOLE_SIZE;
    if (bytes == 0 || bytes / texel > caps.max_texel_elements) {
      const VkDeviceSize al = std::max<VkDeviceSize>(caps.min_texel_offset_alignment, texel);
      base = t.offset / al * al;
      range = (t.offset + t.range - base + texel - 1) / texel * texel;
      if (range / texel > caps.max_texel_elements)
        fail(ErrorCategory::Unsupported, "a texel view of {} texels exceeds maxTexelBufferElements {}", range / texel,
             caps.max_texel_elements);
    }
    const auto key = std::make_tuple(t.buffer, t.dtype, t.scalar, base, range);
    if (auto it = views_.find(key); it != views_.end()) return {it->second, base / texel};
    VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
    vi.buffer = t.buffer;
    vi.format = t.dtype == plan::DType::F16 ? (t.scalar ? VK_FORMAT_R16_SFLOAT : VK_FORMAT_R16G16B16A16_SFLOAT)
                                            : (t.scalar ? VK_FORMAT_R32_SFLOAT : VK_FORMAT_R32G32B32A32_SFLOAT);
    vi.offset = base;
    vi.range = range;
    VkBufferView v = VK_NULL_HANDLE;
    check(dev_->fn().vkCreateBufferView(d, &vi, nullptr, &v), "vkCreateBufferView");
    views_.emplace(key, v);
    return {v, base / texel};
  };
  size_t di = 0;
  for (const Step& s : steps_) {
    const Dispatch* disp = std::get_if<Dispatch>(&s);
    if (!disp) continue;
    ParamBlock params = disp->params;
    for (uint32_t b = 0; b < kMaxBuffers; ++b) {
      const TexelRange& t = disp->texels[b];
      const View v = texel_view(t.buffer ? t : TexelRange{dummy_.buffer, dummy_.offset, 256, plan::DType::F32});
      tviews[di * kMaxBuffers + b] = v.view;
      if (t.buffer) params.i[2 * b + 1][0] -= int32_t(v.first);
    }
    std::memcpy(params_.mapped + di * ub_stride, &params, sizeof(ParamBlock));
    VkDescriptorBufferInfo* inf = &infos[di * (kMaxBuffers + 1)];
    inf[0] = {params_.buffer, params_.offset + di * ub_stride, sizeof(ParamBlock)};
    for (uint32_t b = 0; b < kMaxBuffers; ++b) {
      const BufferRange& r = disp->buffers[b];
      inf[b + 1] = r.buffer ? VkDescriptorBufferInfo{r.buffer, r.offset, r.range} : VkDescriptorBufferInfo{dummy_.buffer, dummy_.offset, 256};
    }
    for (uint32_t b = 0; b <= kMaxBuffers; ++b) {
      VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
      w.dstSet = sets_[di];
      w.dstBinding = b;
      w.descriptorCount = 1;
      w.descriptorType = b == 0 ? VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      w.pBufferInfo = &inf[b];
      writes.push_back(w);
    }
    for (uint32_t b = 0; b < kMaxBuffers; ++b) {
      VkBufferView& v = tviews[di * kMaxBuffers + b];
      VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
      w.dstSet = sets_[di];
      w.dstBinding = kFirstTexel + b;
      w.descriptorCount = 1;
      w.descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
      w.pTexelBufferView = &v;
      writes.push_back(w);
    }
    ++di;
  }
  if (!writes.empty()) dev_->fn().vkUpdateDescriptorSets(d, uint32_t(writes.size()), writes.data(), 0, nullptr);
  dev_->allocator().flush(params_);

  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  check(dev_->fn().vkBeginCommandBuffer(cmd_, &bi), "vkBeginCommandBuffer");
  if (timestamps_) {
    dev_->fn().vkCmdResetQueryPool(cmd_, queries_, 0, uint32_t(steps_.size() + 1));
    dev_->fn().vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, queries_, 0);
  }
  // Make host writes (inputs, parameters) visible to the first step.
  VkMemoryBarrier host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  host.srcAccessMask = VK_ACCESS_HOST_WRITE_BIT;
  host.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_UNIFORM_READ_BIT | VK_ACCESS_TRANSFER_READ_BIT;
  dev_->fn().vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_HOST_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1,
                       &host, 0, nullptr, 0, nullptr);
  std::vector<Range> written, read;
  auto barrier = [&] {
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    const VkPipelineStageFlags st = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
    dev_->fn().vkCmdPipelineBarrier(cmd_, st, st, 0, 1, &mb, 0, nullptr, 0, nullptr);
    written.clear();
    read.clear();
    ++stats_.barriers;
  };
  VkPipeline bound = VK_NULL_HANDLE;
  di = 0;
  for (size_t si = 0; si < steps_.size(); ++si) {
    std::vector<Range> r, w;
    if (const Dispatch* disp = std::get_if<Dispatch>(&steps_[si])) {
      for (uint32_t b = 0; b < kMaxBuffers; ++b) {
        const BufferRange& br = disp->buffers[b];
        if (!br.buffer) continue;
        (disp->writes[b] ? w : r).push_back({br.buffer, br.offset, br.offset + br.range});
      }
      for (const TexelRange& t : disp->texels)
        if (t.buffer) r.push_back({t.buffer, t.offset, t.offset + t.range});
    } else {
      const CopyStep& c = std::get<CopyStep>(steps_[si]);
      r.push_back({c.src.buffer, c.src.offset, c.src.offset + c.dst.range});
      w.push_back({c.dst.buffer, c.dst.offset, c.dst.offset + c.dst.range});
    }
    bool hazard = false;
    for (const Range& x : r) hazard |= overlaps(written, x);
    for (const Range& x : w) hazard |= overlaps(written, x) || overlaps(read, x);
    if (hazard) barrier();
    read.insert(read.end(), r.begin(), r.end());
    written.insert(written.end(), w.begin(), w.end());
    if (const Dispatch* disp = std::get_if<Dispatch>(&steps_[si])) {
      const VkPipeline p = dev_->pipelines().get(disp->key);
      if (p != bound) {
        dev_->fn().vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, p);
        bound = p;
      }
      dev_->fn().vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, dev_->pipelines().layout(), 0, 1, &sets_[di], 0, nullptr);
      for (int k = 0; k < 3; ++k)
        if (disp->groups[size_t(k)] == 0 || disp->groups[size_t(k)] > caps.max_workgroup_count[size_t(k)])
          fail(ErrorCategory::Internal, "dispatch '{}': {} workgroups in dim {} (device max {})", disp->label,
               disp->groups[size_t(k)], k, caps.max_workgroup_count[size_t(k)]);
      dev_->fn().vkCmdDispatch(cmd_, disp->groups[0], disp->groups[1], disp->groups[2]);
      ++di;
      ++stats_.dispatches;
    } else {
      const CopyStep& c = std::get<CopyStep>(steps_[si]);
      VkBufferCopy bc{c.src.offset, c.dst.offset, c.dst.range};
      dev_->fn().vkCmdCopyBuffer(cmd_, c.src.buffer, c.dst.buffer, 1, &bc);
      ++stats_.copies;
    }
    if (timestamps_) dev_->fn().vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_, uint32_t(si + 1));
  }
  // Make device writes visible to the host.
  VkMemoryBarrier out{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  out.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  out.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  dev_->fn().vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1,
                       &out, 0, nullptr, 0, nullptr);
  check(dev_->fn().vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");
  stats_.pipelines = dev_->pipelines().size();
}

void Program::run() {
  dev_->submit_and_wait(cmd_, fence_, &submitted_);  // submitted_ once the fence reached the queue
}

std::vector<double> Program::step_ms() const {
  if (!timestamps_ || steps_.empty()) return {};
  std::vector<uint64_t> t(steps_.size() + 1);
  check(dev_->fn().vkGetQueryPoolResults(dev_->handle(), queries_, 0, uint32_t(t.size()), t.size() * 8, t.data(), 8,
                              VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
        "vkGetQueryPoolResults");
  const uint32_t bits = dev_->caps().timestamp_valid_bits;
  const uint64_t mask = bits >= 64 ? ~0ull : ((1ull << bits) - 1);
  std::vector<double> ms(steps_.size());
  for (size_t i = 0; i < ms.size(); ++i)
    ms[i] = double((t[i + 1] - t[i]) & mask) * double(dev_->caps().timestamp_period_ns) * 1e-6;
  return ms;
}

double Program::total_ms() const {
  double s = 0;
  for (double v : step_ms()) s += v;
  return s;
}

}  // namespace vilrt::vk
